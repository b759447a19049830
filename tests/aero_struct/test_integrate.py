"""Rung 1, time marching: order of accuracy, exact restart, nonlinear Newton."""
import numpy as np
import pytest
import scipy.linalg as sla

from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer, integrate
from aero_struct.integrate import BDF2, MarchError, march_bdf2, march_heun

SEC = SectionParams()
SYS = CoupledSystem(SEC, Transducer("plunge", 0.2, 1.0), StripTheory(SEC), 6.0)  # below flutter: decays
T_END = 60.0


def _linear_error(scheme, dt):
    x0 = SYS.initial_state()
    n = int(round(T_END / dt))
    F = lambda x, t: SYS.A @ x  # noqa: E731  the linearised model, exact solution by expm
    if scheme == "bdf2":
        res = march_bdf2(F, lambda x: SYS.A, x0, dt, n)
    else:
        res = march_heun(F, x0, dt, n)
    return np.max(np.abs(res.x - sla.expm(SYS.A * T_END) @ x0))


@pytest.mark.parametrize("scheme", ["bdf2", "heun"])
def test_second_order_convergence_on_the_linear_model(scheme):
    e1, e2, e3 = (_linear_error(scheme, dt) for dt in (0.2, 0.1, 0.05))
    # second order: each halving divides the error by 4 (omega dt <= 0.12 for the flap mode: asymptotic)
    assert 3.5 < e1 / e2 < 4.5 and 3.5 < e2 / e3 < 4.5


def test_bdf2_on_a_strongly_nonlinear_problem():
    # x' = -x^2, x(0) = 1: x = 1/(1 + t); the Jacobian changes tenfold, Newton must follow it
    F = lambda x, t: -x**2  # noqa: E731
    jac = lambda x: np.diag(-2 * x)  # noqa: E731
    errs = []
    for dt in (0.2, 0.1):
        res = march_bdf2(F, jac, np.array([1.0]), dt, int(round(9.0 / dt)))
        errs.append(abs(res.x[0] - 0.1))
    assert 3.5 < errs[0] / errs[1] < 4.5


def test_restart_from_both_levels_equals_the_continuous_march():
    x0 = SYS.initial_state(0.05)
    tight = dict(rtol=1e-15, atol=1e-17)  # Newton to round-off, so where it was factorised cannot matter
    whole = march_bdf2(SYS.F, SYS.jacobian, x0, 0.2, 400, **tight)
    first = march_bdf2(SYS.F, SYS.jacobian, x0, 0.2, 200, **tight)
    assert len(first.older) == 2  # x_{n-2}, x_{n-3}: Newton's cubic starting guess
    second = march_bdf2(SYS.F, SYS.jacobian, first.x, 0.2, 200, t0=first.t[-1], x_prev=first.x_prev,
                        older=first.older, **tight)
    np.testing.assert_allclose(second.t, whole.t[200:], rtol=1e-14)
    # what remains is round-off accumulated over 200 steps (measured 3e-13 on states of 0.03)
    np.testing.assert_allclose(second.y, whole.y[200:], rtol=0, atol=2e-12)


def test_non_finite_state_is_reported():
    F = lambda x, t: x**2  # noqa: E731  blows up at t = 1
    with pytest.raises(MarchError):
        march_heun(F, np.array([1.0]), 0.25, 40)


def test_predictor_extrapolates_a_cubic_exactly():
    """Newton starts from the polynomial through the last (up to four) levels: exact for a cubic."""
    p = lambda t: 1.0 - 2.0 * t + 0.5 * t**2 - 0.25 * t**3  # noqa: E731
    h = 0.3
    st = BDF2(np.array([p(0.0)]), h)
    for n in range(1, 6):
        st.commit(np.array([p(n * h)]))
        ts = h * (n - np.arange(min(n + 1, 4)))
        through_levels = np.polyval(np.polyfit(ts, p(ts), ts.size - 1), (n + 1) * h)
        assert st.predictor()[0] == pytest.approx(through_levels, abs=1e-12)
        if n >= 3:
            assert st.predictor()[0] == pytest.approx(p((n + 1) * h), abs=1e-13)


def test_a_step_newton_cannot_take_whole_is_split(monkeypatch):
    """x' = -x^3 from x0 = 3 at dt 0.5: the first steps are too stiff and too nonlinear for one
    modified-Newton solve (h J = -13.5 at the start); each is retaken as a fresh march of 2, 4, ...
    substeps and the march follows the exact 1/sqrt(2 t + 1/x0^2) (measured 5.4e-3 at t = 20, the
    error of the coarse steps through the transient).  Without splitting the same march fails."""
    F = lambda x, t: -x**3  # noqa: E731
    J = lambda x: np.array([[-3.0 * x[0] ** 2]])  # noqa: E731
    x0 = np.array([3.0])
    r = march_bdf2(F, J, x0, 0.5, 40)
    assert r.stats["split_steps"] >= 1
    assert r.y[-1, 0] == pytest.approx(1.0 / np.sqrt(2.0 * 20.0 + 1.0 / 9.0), rel=0.01)
    monkeypatch.setattr(integrate, "START_SPLIT_MAX", 1)
    with pytest.raises(MarchError, match="did not converge"):
        march_bdf2(F, J, x0, 0.5, 40)
