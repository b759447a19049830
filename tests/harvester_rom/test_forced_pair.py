"""Rung 6 (ROM), the forced pair on strip theory (basis.with_forced_pair, basis 'forced'): the flutter
pair and the system's response to the cubic spring at the flutter frequency, tested by the adjoint's
response at the pitch angle.  What it must be, exactly: W V = I, the flutter pair's eigenvalues in
L, and the reduced transfer function from the spring's force to alpha equal to the full model's at
sigma = i omega_F with its derivative (two-sided rational interpolation).  What it gives, measured:
the strip-theory cycle at U* 7 to a few percent in every output, the voltage the paper's basis
loses a fifth of included.  With the forced pair at the full model's first-harmonic cycle frequency
instead (basis 'forced:harmonic'), the reduced model's first-harmonic cycle is the full model's,
exactly, and the marched cycle follows it where the flutter pair's frequency has moved away."""
import numpy as np
import pytest

from aero_struct import InputError, SectionParams, Transducer
from analysis.runs import rom_lco, run_lco, system_factory
from harvester_rom import build_rom

TR = Transducer("plunge", 0.2, 1.0)
AT = system_factory("strip", SectionParams(), TR)


@pytest.fixture(scope="module")
def forced7():
    return build_rom(AT, 7.0, "forced", 7.0)


def transfer(A, b, c, s):
    """c^T (s I - A)^-1 b and its derivative in s, -c^T (s I - A)^-2 b."""
    x = np.linalg.solve(s * np.eye(A.shape[0]) - A, b)
    return c @ x, -c @ np.linalg.solve(s * np.eye(A.shape[0]) - A, x)


def test_biorthonormal_and_the_flutter_pair_kept(forced7):
    b = forced7.basis
    assert b.m == 4 and [role for role, _ in b.modes] == ["flutter"]
    assert b.real_form_error() < 1e-12
    lam = b.modes[0][1].eigenvalue
    assert b.forced_shift == pytest.approx(1j * lam.imag, abs=0.0)
    # W's flutter rows are psi's, so L is block triangular and carries lambda_F exactly
    assert np.abs(forced7.eigenvalues() - lam).min() < 1e-13
    assert np.abs(forced7.eigenvalues() - lam.conjugate()).min() < 1e-13


def test_the_reduced_transfer_function_interpolates_the_full_one_at_the_shift(forced7):
    """From the spring's force b_nl to alpha: value and slope equal at sigma (round-off of dense
    16 x 16 solves: measured 7e-16 and 1.0e-15 relative), and not elsewhere (at 2 sigma 2.0 % apart)."""
    s, b = forced7.system, forced7.basis
    A = np.asarray(s.equilibrium_jacobian())
    e_alpha = np.zeros(s.n)
    e_alpha[1] = 1.0
    sigma = b.forced_shift
    full = transfer(A, s.b_nl, e_alpha, sigma)
    red = transfer(forced7.L, b.W @ s.b_nl, b.V[1], sigma)
    assert abs(red[0] - full[0]) < 1e-10 * abs(full[0])
    assert abs(red[1] - full[1]) < 1e-9 * abs(full[1])
    off = transfer(A, s.b_nl, e_alpha, 2 * sigma)[0], transfer(forced7.L, b.W @ s.b_nl, b.V[1], 2 * sigma)[0]
    assert abs(off[1] - off[0]) > 1e-3 * abs(off[0])


def test_the_forced_reduced_model_carries_the_cycle_and_its_voltage(forced7):
    """U* 7, BDF2 dt 0.2 on both models, cycle of the last 1000 tau.  Measured: alpha +0.2 %,
    xi -3.4 %, v +0.7 %, <p> +3.5 %, period +0.02 %, phase of xi on alpha -0.1 deg (the paper's
    basis: v -21.9 %, <p> -27.9 %, phase +24 deg; test_rom_march.py)."""
    f = run_lco(forced7.system, "bdf2", 0.2).measure
    r = rom_lco(forced7, "bdf2", 0.2).measure
    assert f.status == r.status == "settled"
    assert abs(r.alpha / f.alpha - 1.0) < 0.01
    assert abs(r.xi / f.xi - 1.0) < 0.05
    assert abs(r.v / f.v - 1.0) < 0.02
    assert abs(r.power / f.power - 1.0) < 0.06
    assert abs(r.period / f.period - 1.0) < 0.005
    assert abs(r.phase_xi_alpha_deg - f.phase_xi_alpha_deg) < 1.0


def test_a_growing_forced_pair_is_refused():
    """Strip theory, U* 10: the forced pair's interpolant has the pole +1.37 (measured), which no mode of
    the full model has (its least damped other mode decays): refused in one line, not marched."""
    with pytest.raises(InputError, match=r"^basis 'forced': the forced pair has the growing pole \+1\.37"):
        build_rom(AT, 10.0, "forced")



def test_at_the_first_harmonic_frequency_the_reduced_first_harmonic_cycle_is_the_full_one():
    """U* 8: the forced pair at the full model's first-harmonic frequency puts x_F = (sigma I - A)^-1
    b_nl in the span of V, so the reduced response at sigma is the full one and both first-harmonic
    balances find the same cycle.  The frequency comes from the fixed point on the reduced model
    (model.forced_at_harmonic, 4 steps here), the full model's from the scan of its own response:
    they agree to the fixed point's and brentq's 1e-9 (measured 1.3e-12), the cycles to 4e-12
    relative.  At the flutter pair's frequency (0.0570, against the cycle's 0.0830) xi differs by -15 %."""
    harmonic = build_rom(AT, 8.0, "forced:harmonic")
    full, reduced = harmonic.first_harmonic()
    assert harmonic.basis.forced_shift.imag == pytest.approx(full.omega, rel=2e-9)
    assert max(map(abs, reduced.errors_pct(full).values())) < 1e-6  # percent (the phase: degrees)
    full, reduced = build_rom(AT, 8.0, "forced").first_harmonic()
    assert reduced.errors_pct(full)["xi"] < -10.0


def test_the_forced_pair_at_the_first_harmonic_frequency_carries_the_cycle_at_u8():
    """U* 8, BDF2 dt 0.2 on both models, cycle of the last 1000 tau.  Measured: alpha +0.40 %,
    xi +1.06 %, v -3.39 %, <p> -1.53 %; the forced pair at the flutter pair's frequency: +1.00,
    -12.00, +3.54, +17.76 %."""
    f = run_lco(AT(8.0), "bdf2", 0.2).measure
    errors = {}
    for basis in ("forced:harmonic", "forced"):
        r = rom_lco(build_rom(AT, 8.0, basis), "bdf2", 0.2).measure
        assert r.status == f.status == "settled"
        errors[basis] = {k: getattr(r, k) / getattr(f, k) - 1.0 for k in ("alpha", "xi", "v", "power")}
    e = errors["forced:harmonic"]
    assert abs(e["alpha"]) < 0.01 and abs(e["xi"]) < 0.02 and abs(e["v"]) < 0.05 and abs(e["power"]) < 0.03
    assert errors["forced"]["xi"] < -0.1 and errors["forced"]["power"] > 0.15


def test_no_first_harmonic_cycle_below_the_boundary_is_refused():
    """U* 6 lies below strip theory's boundary 6.3246: no cycle, so no frequency for the forced pair."""
    with pytest.raises(InputError, match="^no first-harmonic cycle"):
        build_rom(AT, 6.0, "forced:harmonic")


def test_the_frequency_does_not_cure_a_growing_forced_pole():
    """Strip theory, pitch chi 1 r 1 at U* 7: the forced pair's pole grows at the flutter pair's
    frequency (+0.0464) and at the cycle's (+0.0452, measured); refused in one line naming the basis."""
    at = system_factory("strip", SectionParams(), Transducer("pitch", 1.0, 1.0))
    with pytest.raises(InputError, match=r"^basis 'forced:harmonic': the forced pair has the growing pole \+0\.045"):
        build_rom(at, 7.0, "forced:harmonic")


def test_a_frequency_that_does_not_settle_is_refused(monkeypatch):
    """U* 8 takes 4 steps of the fixed point (the test above); allowed 2, the basis is refused in
    one line that names the last frequency and the basis to take instead, not built on an
    unsettled shift."""
    import harvester_rom.model as model

    monkeypatch.setattr(model, "HARMONIC_ITERATIONS", 2)
    with pytest.raises(InputError, match=r"^basis 'forced:harmonic': the forced pair's frequency did not settle "
                                         r"in 2 steps \(last 0\.08\d+\); take --basis forced$"):
        build_rom(AT, 8.0, "forced:harmonic")
