"""Rung 1, the gust input (aero_struct.gust) on strip theory: the lift of the held section after a
sharp-edged gust is the Kussner function of the model's two-lag fit, the free section's response
to a 1-cos gust converges at second order in dt, the turbulence has its spectrum's variance and is
one function of tau per seed, and a bad SPEC is one line."""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer
from aero_struct.gust import KARMAN_A, parse_gust, scan
from aero_struct.integrate import march_bdf2, march_heun
from aero_struct.section import normalisation
from aero_struct.strip import KUSSNER_EPS, KUSSNER_PSI

SEC = SectionParams()
BIN = Path(sys.executable).parent


def kussner(tau):
    """The model's two-lag Kussner function, phi_K = 1 - 0.5 e^(-0.13 tau) - 0.5 e^(-tau)."""
    return 1.0 - sum(p * np.exp(-e * tau) for p, e in zip(KUSSNER_PSI, KUSSNER_EPS))


def test_the_held_section_s_lift_after_a_sharp_edged_gust_is_the_kussner_function():
    """q = q' = 0: the loads from the aerodynamic states driven by w_G/U = 0.01 from tau = 0 are
    D s R 0.01 phi_K(tau) on all three freedoms, to the integration's 1e-12 (the load the
    thin aerofoil takes on at once, -2 pi w_G/U per unit dynamic pressure on the lift, reached as
    tau -> infinity)."""
    w0 = 0.01
    model = StripTheory(SEC, gust=parse_gust(f"step:amp={w0}"))
    zero = np.zeros(3)
    tau = np.array([0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0, 100.0])
    sol = solve_ivp(lambda t, w: model.rhs(w, zero, zero, t), (0.0, tau[-1]), model.equilibrium(), t_eval=tau,
                    method="DOP853", rtol=1e-13, atol=1e-16)
    loads = np.array([model.loads(w, zero, zero) for w in sol.y.T])
    DsR = normalisation(SEC) @ model.R / (math.pi * SEC.mu)
    expect = np.outer(w0 * kussner(tau), DsR)
    assert np.abs(loads - expect).max() <= 1e-10 * np.abs(DsR).max() * w0
    assert model.R[0] == pytest.approx(-2.0 * math.pi) and kussner(tau[-1]) == pytest.approx(1.0, abs=1e-5)


def _march(scheme: str, dt: float) -> np.ndarray:
    gust = parse_gust("1-cos:amp=0.01,length=20,start=5")
    system = CoupledSystem(SEC, Transducer("plunge", 0.2, 1.0), StripTheory(SEC, gust=gust), 6.0)
    n = int(round(60.0 / dt))
    x0 = system.equilibrium()
    if scheme == "bdf2":
        return march_bdf2(system.F, system.jacobian, x0, dt, n).x
    return march_heun(system.F, x0, dt, n).x


def _exact() -> np.ndarray:
    gust = parse_gust("1-cos:amp=0.01,length=20,start=5")
    system = CoupledSystem(SEC, Transducer("plunge", 0.2, 1.0), StripTheory(SEC, gust=gust), 6.0)
    sol = solve_ivp(lambda t, x: system.F(x, t), (0.0, 60.0), system.equilibrium(), method="DOP853",
                    rtol=1e-12, atol=1e-15, max_step=0.5)
    return sol.y[:, -1]


@pytest.mark.parametrize("scheme", ["bdf2", "heun"])
def test_the_response_to_a_1_cos_gust_converges_at_second_order(scheme):
    """U* 6 (below the boundary), plunge chi 0.2 r 1, the section at rest: at tau 60 the march's
    error against the converged solution falls by 4 per halving of dt (the gust's second
    derivative jumps at its ends: still second order)."""
    exact = _exact()
    e = [np.abs(_march(scheme, dt) - exact).max() for dt in (0.2, 0.1, 0.05)]
    assert np.abs(exact[:3]).max() > 1e-3  # the gust moved the section
    assert 3.5 < e[0] / e[1] < 4.5 and 3.5 < e[1] / e[2] < 4.5, e


def test_profiles():
    g = parse_gust("1-cos:amp=0.02,length=20,start=10")
    assert g(9.9) == 0.0 and g(20.0) == pytest.approx(0.02) and g(15.0) == pytest.approx(0.01) and g(30.1) == 0.0
    s = parse_gust("sine:amp=0.01,k=0.1,start=5,stop=50")
    assert s(5.0 + math.pi / 0.2) == pytest.approx(0.01) and s(51.0) == 0.0 and s(4.0) == 0.0
    assert np.array_equal(g(np.array([0.0, 20.0])), np.array([0.0, 0.02]))


@pytest.mark.parametrize("kind", ["dryden", "vonkarman"])
def test_turbulence_has_the_spectrum_s_variance_and_one_signal_per_seed(kind):
    """The filter's stationary variance (the Lyapunov solution) is (1/pi) int_0^inf |H(i omega)|^2
    d omega, by quadrature: sigma^2 for Dryden, whose filter is its spectrum exactly (the von Karman
    fit rolls off above L omega = 10 and gives 0.962 sigma^2); 100 000 tau of samples at L = 20 b
    (5000 scale lengths: the standard error of the variance about 3 %) within 10 %; the signal at a
    time does not depend on what was asked before."""
    from scipy.integrate import quad

    spec = f"{kind}:sigma=0.004,scale=20,seed=7"
    g = parse_gust(spec)
    A, B, C = g.filter()
    h2 = lambda w: abs(C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B)) ** 2  # noqa: E731
    quadrature = sum(quad(h2, a, b, limit=200)[0] for a, b in ((0.0, 0.05), (0.05, 1.0), (1.0, np.inf))) / np.pi
    var = g.variance() / 0.004**2
    assert g.variance() == pytest.approx(quadrature, rel=1e-6)
    if kind == "dryden":
        assert var == pytest.approx(1.0, rel=1e-10)
    y = g(np.arange(0.0, 100_000.0, 0.5))
    assert np.var(y) / 0.004**2 == pytest.approx(var, rel=0.10)
    late_first = parse_gust(spec)
    at = late_first(np.array([5000.3, 12.7]))
    assert np.array_equal(at, g(np.array([5000.3, 12.7])))
    assert not np.array_equal(y[:1000], parse_gust(f"{kind}:sigma=0.004,scale=20,seed=8")(np.arange(0.0, 500.0, 0.5)))
    assert parse_gust(f"{kind}:sigma=0.004,scale=20,seed=7,start=100")(99.9) == 0.0


@pytest.mark.parametrize("kind", ["dryden", "vonkarman"])
def test_the_samplers_scan_is_the_recursion(kind):
    """gust.scan (the doubling scan the sampler draws a block with) against the loop x_k = Phi x_(k-1)
    + m_k on 5000 random rows, for each filter's Phi (Dryden's a Jordan block): measured 2.4e-14 and
    9.9e-15 of the largest state, round-off of a different summation order."""
    Phi = parse_gust(f"{kind}:sigma=0.004,scale=20,seed=7")._sampled.Phi
    m = np.random.default_rng(0).standard_normal((5000, Phi.shape[0]))
    ref = [m[0]]
    for row in m[1:]:
        ref.append(Phi @ ref[-1] + row)
    ref = np.array(ref)
    assert np.abs(scan(Phi, m) - ref).max() <= 1e-12 * np.abs(ref).max()


def test_the_von_karman_fit_against_its_spectrum():
    """|H(i omega)|^2 / (pi Phi(omega)) within 1 % for L omega <= 1 and 4.5 % up to 10."""
    g = parse_gust("vonkarman:sigma=1,scale=1,seed=0")
    A, B, C = g.filter()
    for x in np.logspace(-3, 1, 41):
        H = C @ np.linalg.solve(1j * x * np.eye(3) - A, B)
        phi = (1.0 + 8.0 / 3.0 * (KARMAN_A * x) ** 2) / (1.0 + (KARMAN_A * x) ** 2) ** (11.0 / 6.0) / math.pi
        assert abs(abs(H) ** 2 / (math.pi * phi) - 1.0) <= (0.01 if x <= 1.0 else 0.046), x


@pytest.mark.parametrize("spec, words", [
    ("wind:amp=1", "unknown profile 'wind'"),
    ("1-cos:amp=0.01", "missing length"),
    ("1-cos:amp=0.01,length=-2", "length must be > 0"),
    ("1-cos:amp=0.01,length=20,start=-1", "start must be >= 0"),
    ("sine:amp=0.01,k=0.1,start=10,stop=5", "stop must be after start"),
    ("step:0.01", "is not KEY=VALUE"),
    ("step:amp=nan", "amp must be finite"),
    ("dryden:sigma=0.01,scale=20,seed=x", "seed must be an integer"),
])
def test_a_bad_spec_is_one_line_and_exit_code_2(spec, words):
    out = subprocess.run([str(BIN / "aeroharvest"), "lco", "--gust", spec, "--t-end", "10", "--window", "5"],
                         capture_output=True, text=True, timeout=120)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and words in lines[0], out.stderr


def test_the_reduced_model_takes_no_gust_and_says_so():
    words = "--gust is for the full model"
    out = subprocess.run([str(BIN / "aeroharvest"), "lco", "--gust", "step:amp=0.01", "--model", "rom"],
                         capture_output=True, text=True, timeout=120)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and words in lines[0], out.stderr
