"""Rung 5 on strip theory: the U* = 7 plunge-mounted cycle (chi 0.2, r 1, beta 100)."""
import numpy as np
import pytest

from aero_struct import SectionParams, Transducer
from aero_struct.section import stiffness_diagonal
from analysis.runs import run_lco, system_factory

SEC = SectionParams()
TR = Transducer("plunge", 0.2, 1.0)
KEYS = ("alpha", "xi", "v", "power", "period")


@pytest.fixture(scope="module")
def runs():
    system = system_factory("strip", SEC, TR)(7.0)
    return {
        "bdf2_0.2": run_lco(system, "bdf2", 0.2),
        "bdf2_0.1": run_lco(system, "bdf2", 0.1),
        "heun_0.05": run_lco(system, "heun", 0.05),
    }


def _rel(a, b, key):
    return abs(getattr(a.measure, key) / getattr(b.measure, key) - 1.0)


def test_the_cycle_is_settled_and_the_first_harmonic_balance_predicts_it(runs):
    """The cubic spring's first-harmonic balance on the full model (no march) gives the cycle's pitch
    amplitude, voltage and period: it leaves out the third harmonic, measured -1.5 %, +1.6 % and
    -0.46 % from the march (0.05158 against 0.05238 rad, period 73.98 against 74.32)."""
    from harvester_rom.harmonic import first_harmonic, full_response

    m = runs["bdf2_0.2"].measure
    assert m.status == "settled" and m.cycles >= 10
    system = system_factory("strip", SEC, TR)(7.0)
    flutter_pair = max(np.linalg.eigvals(system.A), key=lambda z: z.real if z.imag > 1e-3 else -np.inf)
    h = first_harmonic(system, full_response(system), flutter_pair.imag)
    assert h.alpha == pytest.approx(m.alpha, rel=0.02)
    assert h.v == pytest.approx(m.v, rel=0.02)
    assert h.period == pytest.approx(m.period, rel=0.01)


def test_dt_halving_changes_the_cycle_by_less_than_1e_4(runs):
    # the paper: halving dt to 0.1 changes the cycle by less than 0.01 % (measured here <= 6.4e-5)
    for key in KEYS:
        assert _rel(runs["bdf2_0.2"], runs["bdf2_0.1"], key) < 1e-4, key


def test_bdf2_at_0_2_agrees_with_heun_at_0_05(runs):
    # BDF2's own error at dt 0.2, by Richardson from the halving above, is 4/3 x (<= 6.4e-5); Heun at 0.05
    # adds its own O(dt^2) error: the two schemes must agree to 2e-4 (measured <= 8.7e-5, the period)
    for key in KEYS:
        assert _rel(runs["bdf2_0.2"], runs["heun_0.05"], key) < 2e-4, key
    assert abs(runs["bdf2_0.2"].measure.phase_xi_alpha_deg - runs["heun_0.05"].measure.phase_xi_alpha_deg) < 1e-2


def test_the_transient_overshoot_is_not_reported(runs):
    run = runs["bdf2_0.2"]
    m = run.measure
    # the response overshoots on its way up (as the paper describes for the flow model)
    assert m.alpha_max_record > 1.03 * m.alpha
    # what is reported is the settled cycle: the half peak-to-peak of the very last whole cycle
    last = (run.t >= m.t_end - m.period) & (run.t <= m.t_end)
    alpha = run.q[last, 1]
    assert m.alpha == pytest.approx(0.5 * (alpha.max() - alpha.min()), rel=5e-5)  # sampling of the raw maximum


def test_transducer_work_equals_the_power_in_the_load(runs):
    # v' = q_j' - lambda v  =>  <kappa v q_j'> = kappa lambda <v^2> = (k_j / U*) <chi v^2 / r> over whole cycles
    run = runs["bdf2_0.2"]
    m = run.measure
    span = (run.t >= m.t_start) & (run.t <= m.t_end)
    t = run.t[span]
    kappa = TR.kappa(SEC, 7.0)
    mech = np.trapezoid(kappa * run.v[span] * run.qd[span, 0], t) / (t[-1] - t[0])
    elec = stiffness_diagonal(SEC, 7.0)[0] / 7.0 * np.trapezoid(run.power[span], t) / (t[-1] - t[0])
    # the sample span differs from the crossing span by < dt at each end: 2 dt / span ~ 4e-4 of a cycle's work
    assert mech == pytest.approx(elec, rel=1e-3)
    np.testing.assert_allclose(run.power, 0.2 * run.v**2 / 1.0, rtol=1e-15)
    assert m.power_common == pytest.approx(0.04 * m.power, rel=1e-15)


@pytest.mark.parametrize("scheme, dt", [("bdf2", 0.2), ("heun", 0.05)])
def test_the_compiled_march_takes_the_steps_of_aero_struct_integrate(scheme, dt):
    """run_lco marches strip theory through harvester_rom.compiled: the same algorithm, so the same
    states to the rounding of the inverse and the matrix products (measured 2.4e-14 of the largest
    state over 3000 tau, BDF2 with the same 30 000 Newton iterations) and the same cycle."""
    from aero_struct.integrate import march_bdf2, march_heun

    system = system_factory("strip", SEC, TR)(7.0)
    run = run_lco(system, scheme, dt)
    x0, n = system.initial_state(), run.t.size - 1
    ref = march_bdf2(system.F, system.jacobian, x0, dt, n) if scheme == "bdf2" else march_heun(system.F, x0, dt, n)
    cols = system.structure_indices()
    np.testing.assert_allclose(run.march.y, ref.y[:, cols], rtol=0, atol=1e-12 * np.abs(ref.y).max())
    if scheme == "bdf2":
        assert run.march.stats["newton_iterations"] == ref.stats["newton_iterations"]
