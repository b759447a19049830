"""Rung 5 on a tiny mesh: the BDF2 march of the coupled flow model is second order in dt, and a
march interrupted and restarted from its checkpoint equals the continuous one to the last bit."""
import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, Transducer
from euler_flow import EulerFlow
from euler_flow.march import Progress, march, read_checkpoint

SEC = SectionParams()


@pytest.fixture(scope="module")
def system16():
    fl = EulerFlow(SEC, mach=0.10, mesh="16x6")
    return CoupledSystem(SEC, Transducer("plunge", 0.2, 1.0), fl, 7.0)


def test_dt_halving_is_second_order(system16):
    """BDF2 is second order: the difference between successive halvings of dt falls by 4.

    The impulsive start of the flow on the pitched mesh excites stiff acoustic modes whose start-up
    error does not follow the asymptotic order, so each march starts on the smooth trajectory: at
    tau = 10 of a reference march (dt = 0.05), with x_prev taken from the same record at 10 - dt, and
    runs 8 tau with dt = 0.4, 0.2, 0.1 (Newton to 1e-13 relative, far below the differences)."""
    S = system16
    ref = march(S, 0.05, 200, window=1000, rtol=1e-13, record=lambda x: x)
    ends = []
    for dt in (0.4, 0.2, 0.1):
        back = int(round(dt / 0.05))
        r = march(S, dt, int(round(8.0 / dt)), x0=ref.y[200], x_prev=ref.y[200 - back], window=1000, rtol=1e-13)
        ends.append(r.y[-1, 0:6])
    d = [np.abs(ends[k] - ends[k + 1]).max() for k in range(2)]
    assert d[1] > 1e-10  # the differences are discretisation error, not Newton or round-off error
    # Richardson: (e_0.4 - e_0.2) / (e_0.2 - e_0.1) = 2^p.  Measured 3.60 (and 3.51 for 0.2/0.1/0.05):
    # p = 1.8, not exactly 2, because the flow has modes at every |lambda| dt ~ 1 over this range (acoustic
    # modes of cells from 0.017 b to 10 b at c = 10), whose BDF2 error is not yet asymptotic.  A first-order
    # scheme would give 2: the band 3.0..4.6 (p = 1.6..2.2) separates the two.
    assert 3.0 < d[0] / d[1] < 4.6


def test_restart_equals_continuous_run(system16, tmp_path):
    S = system16
    n, win = 60, 10
    reports = []
    cont = march(S, 0.2, n, window=win, progress=reports.append)
    assert [p.step for p in reports] == list(range(win, n + 1, win))
    assert all(isinstance(p, Progress) and p.newton_iterations >= win for p in reports)
    assert reports[-1].tau == pytest.approx(n * 0.2)
    cp = tmp_path / "march.npz"
    part = march(S, 0.2, n, window=win, checkpoint=cp, stop_after=3)  # interrupted after 3 windows
    assert not part.stats["complete"] and part.stats["steps"] == 3 * win
    data = read_checkpoint(cp)
    assert int(data["step"]) == 3 * win
    assert np.array_equal(data["x"], part.x) and np.array_equal(data["x_prev"], part.x_prev)
    rest = march(S, 0.2, n, window=win, checkpoint=cp)
    assert rest.stats["restarted_at"] == 3 * win and rest.stats["complete"]
    # the same floating-point operations: identical to the last bit, records and both BDF2 levels
    assert np.array_equal(rest.y, cont.y)
    assert np.array_equal(rest.x, cont.x) and np.array_equal(rest.x_prev, cont.x_prev)
    assert rest.stats["newton_iterations"] == cont.stats["newton_iterations"]
    # a checkpoint of another case is refused
    other = CoupledSystem(SEC, Transducer("plunge", 0.2, 1.0), S.aero, 7.1)
    with pytest.raises(ValueError, match="another case"):
        march(other, 0.2, n, window=win, checkpoint=cp)



@pytest.fixture(scope="module")
def system32():
    """A cycle large enough (alpha up to 0.075 at U* 8) for the Newton matrix to go stale."""
    fl = EulerFlow(SEC, mach=0.10, mesh="32x10")
    return CoupledSystem(SEC, Transducer("plunge", 0.2, 1.0), fl, 8.0)


def test_factor_library_changes_the_cost_not_the_solution(system32, tmp_path):
    """Kept factorisations change only the matrix Newton iterates with: 150 tau with the library
    equal the march that keeps only the factor in use to the Newton tolerance (measured 2.6e-7
    in delta, 8e-8 in alpha), with no more factorisations (measured 4 against 5); interrupted and
    restarted with several factors kept, the march is still identical to the last bit."""
    S = system32
    n, x0 = 750, S.initial_state(0.05)
    lib = march(S, 0.2, n, x0=x0, window=n, keep_factors=16)
    one = march(S, 0.2, n, x0=x0, window=n, keep_factors=1)
    scale = np.abs(one.y[:, 0:3]).max(axis=0)
    assert np.all(np.abs(lib.y[:, 0:3] - one.y[:, 0:3]).max(axis=0) <= 1e-5 * scale)
    assert lib.stats["factorisations"] <= one.stats["factorisations"]
    assert lib.stats["factors_kept"] >= 2
    cp = tmp_path / "march.npz"
    part = march(S, 0.2, n, x0=x0, window=250, checkpoint=cp, stop_after=2)
    assert read_checkpoint(cp)["lib_x"].shape[0] >= 2
    rest = march(S, 0.2, n, x0=x0, window=250, checkpoint=cp)
    assert rest.stats["restarted_at"] == 500 and not part.stats["complete"]
    assert np.array_equal(rest.y, lib.y) and np.array_equal(rest.x, lib.x)
