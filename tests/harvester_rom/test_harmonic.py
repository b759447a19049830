"""The first-harmonic balance of the cubic spring (harvester_rom.harmonic) against marched cycles.

Strip theory, plunge, chi 0.2, r 1, basis paper at 7.0.  The first harmonic leaves out the third
harmonic of the cycle, so it is close but not exact; measured at U* = 7.0, against the settled
cycle of the full BDF2 march (dt 0.2) and of the reduced Heun march (dt 0.2), the differences are
alpha -1.5 / -1.9 %, period -0.46 / -0.06 %, mean power +2.8 / +3.0 %, phase -0.08 / +0.02 deg
(full / reduced); they grow with the amplitude (U* 8.0: alpha -3.2 / -4.2 %)."""
import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer
from aero_struct.cycles import measure_cycle
from aero_struct.integrate import march_bdf2
from euler_flow import EulerFlow
from harvester_rom import build_rom
from harvester_rom.harmonic import HarmonicBalanceError, full_response

SEC = SectionParams()
TR = Transducer("plunge", 0.2, 1.0)


def _strip_at(u):
    return CoupledSystem(SEC, TR, StripTheory(SEC), u)


def _measure(t, q, v, power):
    return measure_cycle(t, q[:, 1], q[:, 0], q[:, 2], v, power, 1000.0, TR.common_factor(SEC))


@pytest.fixture(scope="module")
def rom7():
    return build_rom(_strip_at, 7.0, "paper", 7.0)


def _close(h, m):
    assert h.alpha == pytest.approx(m.alpha, rel=0.03)
    assert h.period == pytest.approx(m.period, rel=0.01)
    assert h.power == pytest.approx(m.power, rel=0.05)
    assert h.phase_xi_alpha_deg == pytest.approx(m.phase_xi_alpha_deg, abs=0.5)


def test_first_harmonic_of_the_full_model_matches_its_marched_cycle(rom7):
    full, _ = rom7.first_harmonic()
    s = rom7.system
    r = march_bdf2(s.F, s.jacobian, s.initial_state(), 0.2, 15000)
    _close(full, _measure(r.t, r.y[:, 0:3], r.y[:, s.iv], s.power(r.y[:, s.iv])))


def test_first_harmonic_of_the_basis_matches_the_reduced_march(rom7):
    _, reduced = rom7.first_harmonic()
    run = rom7.march(3000.0, 0.2, "heun")
    _close(reduced, _measure(run.t, run.q, run.v, run.power))


def test_no_cycle_below_the_flutter_boundary():
    with pytest.raises(HarmonicBalanceError, match="no first-harmonic cycle"):
        build_rom(_strip_at, 6.0, "paper", 6.0).first_harmonic()


def test_flow_model_response_equals_the_dense_solve():
    """On 16x6 the bordered shift-invert solve of (i omega I - A) X = b_nl equals a dense solve of
    the whole coupled Jacobian to round-off (measured 8e-12 relative; its condition number is 1.6e9)."""
    s = CoupledSystem(SEC, TR, EulerFlow(SEC, mach=0.10, mesh="16x6"), 7.0)
    A = s.jacobian(s.equilibrium()).toarray()
    omega = 0.08
    dense = np.linalg.solve(1j * omega * np.eye(s.n) - A, s.b_nl.astype(complex))
    np.testing.assert_allclose(full_response(s)(omega), dense, rtol=0, atol=1e-9 * np.abs(dense).max())


def test_strip_cubic_is_the_spring_and_has_no_slaved_part(rom7):
    """Strip theory's only nonlinearity is the spring: the direct cubic of the flutter pair is the
    spring's, and B = 0 leaves no slaved quadratic terms."""
    c = rom7.flutter_cubic_terms()
    assert c.direct == pytest.approx(c.spring, rel=1e-9)
    assert abs(c.slaved) <= 1e-12 * abs(c.direct)
