"""The coupled flow model on the paper mesh (slow): baseline flutter boundary, Mach trend, mesh
spread, transducer shift directions, the mode table at the construction point and the limit cycle.

Reference values are the paper's (Tables 1-3); tolerances are the issue's acceptance bounds or,
for quantities the paper states without a bound, the agreement measured here with the reason."""
import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer
from aero_struct.stability import flutter_boundary as strip_boundary
from euler_flow import EulerFlow
from euler_flow.eigen import flutter_boundary, mode_table

pytestmark = pytest.mark.slow
SEC = SectionParams()


@pytest.fixture(scope="module")
def flow96():
    return EulerFlow(SEC, mach=0.10, mesh="96x32")


@pytest.fixture(scope="module")
def baseline(flow96):
    return flutter_boundary(flow96, SEC, Transducer(), 5.5, 10.0, 0.5, 1e-6)


def test_baseline_flutter_boundary(baseline):
    strip = strip_boundary(lambda u: CoupledSystem(SEC, Transducer(), StripTheory(SEC), u)).ustar_f
    # paper Table 2: 6.2889 / 0.0835 (measured here 6.3242 / 0.08366)
    assert baseline.ustar_f == pytest.approx(6.2889, rel=0.01)
    assert baseline.omega_f == pytest.approx(0.0835, rel=0.02)
    assert baseline.ustar_f < strip
    assert baseline.message == ""  # no other oscillatory mode is unstable at the boundary


def test_boundary_falls_with_mach(baseline):
    u = [baseline.ustar_f]
    for mach in (0.20, 0.30):
        u.append(flutter_boundary(EulerFlow(SEC, mach=mach, mesh="96x32"), SEC, Transducer(), 5.5, 10.0, 0.5, 1e-6).ustar_f)
    assert u[0] > u[1] > u[2]


def test_mesh_spread(baseline):
    u = [baseline.ustar_f] + [flutter_boundary(EulerFlow(SEC, mach=0.10, mesh=m), SEC, Transducer(), 5.5, 10.0, 0.5,
                                               1e-6).ustar_f for m in ("64x24", "128x48")]
    assert (max(u) - min(u)) / u[0] < 0.005


def test_transducer_shift_directions(flow96, baseline):
    """chi = 0.5, r = 10: the strip-theory directions (plunge down, pitch up by tens of percent, flap down
    and weaker).  Measured: 6.1085 (-3.4 %), 7.9715 (+26.0 %), 6.3038 (-0.33 %)."""
    b = baseline.ustar_f
    shift = {m: flutter_boundary(flow96, SEC, Transducer(m, 0.5, 10.0), 5.5, 12.0, 0.5, 1e-6).ustar_f - b
             for m in ("plunge", "pitch", "flap")}
    assert shift["plunge"] < 0.0
    assert shift["pitch"] / b > 0.1
    assert shift["flap"] < 0.0 and abs(shift["flap"]) < abs(shift["plunge"])


def test_mode_table_at_the_construction_point(flow96):
    ustar, r = 7.0, 1.0
    S = CoupledSystem(SEC, Transducer("plunge", 0.2, r), flow96, ustar)
    table = mode_table(S)
    flutter = table[0]
    # paper Table 1: +0.02162 +- 0.07490i, plunge 0.91, pitch 0.09 (measured +0.02039 + 0.07526i, 0.91/0.09).
    # The growth rate is the small difference of aerodynamic and structural work; the +0.56 % offset of this
    # model's boundary from the paper's moves it by ~5 %: 10 % on Re, 2 % on Im.
    assert flutter.type == "pair" and flutter.eigenvalue.real > 0.0
    assert flutter.eigenvalue.real == pytest.approx(0.02162, rel=0.10)
    assert flutter.eigenvalue.imag == pytest.approx(0.07490, rel=0.02)
    assert flutter.shares[0] == pytest.approx(0.91, abs=0.02) and flutter.shares[2] < 0.01
    flap = min(table, key=lambda m: abs(m.eigenvalue - (-0.00717 + 0.56697j)))
    assert flap.type == "pair" and flap.shares[2] > 0.99 and -0.02 < flap.eigenvalue.real < 0.0
    assert flap.eigenvalue.imag == pytest.approx(0.56697, rel=0.01)
    lag = [m for m in table if m.type == "real" and m.shares[0] > 0.99 and m.participation["structural"] > 0.5]
    assert len(lag) == 1 and lag[0].eigenvalue.real == pytest.approx(-0.02904, rel=0.03)
    pole = table[-1]
    assert pole.type == "real" and pole.participation["electrical"] > 0.05
    assert pole.eigenvalue.real == pytest.approx(-1.0 / (ustar * r), rel=0.05)


def test_limit_cycle_at_the_construction_point(flow96):
    """U* = 7, plunge, chi 0.2, r 1, beta 100, dt 0.2, 3000 tau from alpha(0) = 0.01, measured over whole
    cycles in the last 1000 tau (paper Table 3: alpha 0.0534, xi 0.1546, v 0.0778, power 6.08e-4), with
    the transient overshoot above the settled amplitude (paper: alpha 0.0573 in the 4th cycle).
    Measured (Newton rtol 1e-10): alpha 0.05180 (-3.0 %), xi 0.14869 (-3.8 %), v 0.07504 (-3.6 %),
    power 5.651e-4 (-7.1 %), period 74.96, overshoot 0.05417 in the 2nd cycle from the first upward
    crossing.  The deficit follows from this model's boundary lying 0.56 % above the paper's: the
    excess velocity 7/U*_F - 1 is 10.7 % against 11.3 %, and amplitude ~ sqrt(excess) gives -2.7 %,
    power ~ excess -5 %."""
    from aero_struct.cycles import measure_cycle, upward_crossings
    from euler_flow.march import march

    tr = Transducer("plunge", 0.2, 1.0)
    S = CoupledSystem(SEC, tr, flow96, 7.0)
    res = march(S, 0.2, 15000)
    y, t = res.y, res.t
    m = measure_cycle(t, y[:, 1], y[:, 0], y[:, 2], y[:, 6], tr.power(y[:, 6]), 1000.0, tr.common_factor(SEC))
    assert m.status == "settled"
    assert m.alpha == pytest.approx(0.0534, rel=0.05)
    assert m.xi == pytest.approx(0.1546, rel=0.05)
    assert m.v == pytest.approx(0.0778, rel=0.05)
    assert m.power == pytest.approx(6.08e-4, rel=0.10)
    c = upward_crossings(t, y[:, 1])
    peaks = [np.abs(y[(t >= a) & (t < b), 1]).max() for a, b in zip(c[:-1], c[1:])]
    assert max(peaks[:10]) > m.alpha  # the response overshoots on its way up to the cycle
