"""The reduced model on the Euler flow model (paper section 3), on the tiny 16x8 mesh.

The eigenvectors come from the shift-invert solver (euler_flow.spectrum.FlowEigen.eigensolver,
or build_rom's default for a flow model); "structural" is the
scale-free participation sum_{q,q'} |psi_i^* phi_i| / sum_i |psi_i^* phi_i| (no weights).
Measured on 16x8 at U* = 7.0, plunge, chi 0.2, r 1.0 (where the flutter pair is still stable on
this coarse mesh, -0.0004 + 0.0710i): retained flutter pair participation 0.72 and second pair
-0.0536 + 0.1016i 0.53; max|Psi^H Phi - I| 8.2e-12; |eig(L) - lambda| 4.9e-16; max|B_r|/max|C_r|
9.2e-7.  (16x6, five cell layers with the square far-field cells of the default distribution, has
no plunge lag mode: the spectrum needs at least seven layers to hold the one of finer meshes.)"""
import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer
from euler_flow import EulerFlow
from euler_flow.march import march
from euler_flow.modes import TABLE_EIGEN
from euler_flow.params import MeshParams
from euler_flow.spectrum import FlowEigen
from harvester_rom import build_rom, classify, eigenpairs, select
from harvester_rom.selection import ModeSelectionError, SelectionParams, eligible_pairs
from harvester_rom.tensors import spring_tensor

SEC = SectionParams()
TR = Transducer("plunge", 0.2, 1.0)


@pytest.fixture(scope="module")
def flow16():
    """The free-stream far field, whose spectrum has the paper's second pair (the wake far field,
    the default, has not: its tests are at the end)."""
    return EulerFlow(SEC, mach=0.10, mesh="16x8", far_field="freestream")


@pytest.fixture(scope="module")
def system_at(flow16):
    return lambda u: CoupledSystem(SEC, TR, flow16, u)


@pytest.fixture(scope="module")
def rom16(system_at):
    """The paper basis at U* = 7.0 through build_rom's default eigensolver for a flow model."""
    return build_rom(system_at, 7.0, basis="paper", basis_at=7.0)


@pytest.fixture(scope="module")
def eig16_pole(flow16, system_at):
    """Eigenpairs at U* = 7.0 about the structural shifts and the transducer pole."""
    return eigenpairs(system_at(7.0), FlowEigen(flow16, **TABLE_EIGEN).eigensolver(transducer_pole=True))


def _retained_lambda(rom):
    lam = [m.eigenvalue for _, m in rom.basis.modes]
    return np.array(lam + [np.conj(z) for z, (_, m) in zip(lam, rom.basis.modes) if m.type == "pair"])


def test_default_eigensolver_and_participation_measure(rom16, system_at):
    assert system_at(7.0).aero.has_flow_states and not StripTheory(SEC).has_flow_states
    roles = [r for r, _ in rom16.basis.modes]
    assert roles == ["flutter", "second"] and rom16.m == 4
    flutter, second = (m for _, m in rom16.basis.modes)
    assert flutter.measure == second.measure == "participation"
    # measured 0.741 and 0.645; the flow's convected modes have < 1e-3
    assert flutter.structural_participation > 0.5 and second.structural_participation > 0.5
    # the unweighted norm fraction is what failed with structural_min = 0.1 (measured 0.017, 0.0024)
    assert flutter.structural_fraction < 0.1 and second.structural_fraction < 0.1
    assert flutter.eigenvalue.real > second.eigenvalue.real
    assert flutter.dominant == "plunge" and second.dominant != "flap"
    assert second.eigenvalue.imag > flutter.eigenvalue.imag / 3.0


def test_biorthonormality_of_retained_modes(rom16):
    # measured 2.0e-11 (ARPACK tol 1e-10); W V = I to the same
    assert rom16.basis.biorthonormality_error() < 1e-8
    assert rom16.basis.real_form_error() < 1e-8


def test_reduced_operator_at_construction_velocity_has_retained_eigenvalues(rom16):
    lam = _retained_lambda(rom16)
    ev = np.linalg.eigvals(rom16.L)
    assert max(np.abs(ev - z).min() for z in lam) < 1e-9  # measured 1.6e-13
    assert max(np.abs(lam - z).min() for z in ev) < 1e-9


def test_quadratic_tensor_vanishes_to_difference_noise(rom16):
    # paper: below 1e-5 of max|C_r| over its builds; measured 2.3e-7 here (2.9e-6 on 32x10)
    assert rom16.b_over_c < 1e-5


def test_the_cubic_tensor_is_the_spring_s_with_the_flow_s_own_terms_beside_it(rom16):
    """C_r by third differences of F holds the cubic pitch spring's part (its exact tensor on the
    basis) and the flow's own cubic terms: measured 5.7 % of the spring's max on 16x8 (2.6 % on 96x32)."""
    spring = spring_tensor(rom16.system.b_nl, rom16.basis.V, rom16.basis.W)
    assert np.abs(rom16.C_r - spring).max() < 0.1 * np.abs(spring).max()


def test_added_modes_on_the_flow_model(eig16_pole, system_at):
    """+flap, +lag (the real plunge lag mode) and pairs:N by rule on the flow spectrum, never by
    index, and +electrical (the transducer pole, found with the shift -1/(U* r))."""
    S = system_at(7.0)
    modes = classify(eig16_pole, S)
    assert all(m.measure == "participation" for m in modes)
    paper = select(modes, "paper")
    for name, role in (("+flap", "flap"), ("+lag", "lag")):
        got = select(modes, name)
        assert [m.index for _, m in got[:2]] == [m.index for _, m in paper]
        r, m = got[2]
        assert r == role
        if role == "flap":
            assert m.type == "pair" and m.dominant == "flap" and m.eigenvalue.imag > 0.3
        else:
            assert m.type == "real" and m.dominant == "plunge" and m.eigenvalue.real > -0.1
    # the transducer pole: the real mode of largest electrical participation (measured 0.711 at
    # -0.1439, against -1/(U* r) = -0.1429; the next real mode 0.017)
    r, pole = select(modes, "+electrical")[2]
    assert r == "electrical" and pole.type == "real"
    assert pole.electrical >= SelectionParams().electrical_min_participation
    assert pole.eigenvalue.real == pytest.approx(-S.decay_rate, rel=0.02)
    assert pole.electrical == max(m.electrical for m in modes if m.type == "real")
    assert [r for r, _ in select(modes, "+all")] == ["flutter", "second", "flap", "electrical", "lag"]
    assert [m.index for _, m in select(modes, "pairs:2")] == [m.index for _, m in paper]
    n = len(eligible_pairs(modes, SelectionParams()))
    assert len(select(modes, f"pairs:{n}")) == n
    with pytest.raises(ModeSelectionError, match=f"needs {n + 1} eligible pairs"):
        select(modes, f"pairs:{n + 1}")


def test_strip_theory_keeps_the_weighted_norm_and_the_participation_agrees():
    """On strip theory the default stays the weighted norm fraction (bit-identical results); the
    participation measure picks the same modes there for every named basis at U* = 7."""
    S = CoupledSystem(SEC, TR, StripTheory(SEC), 7.0)
    eig = eigenpairs(S)
    norm, part = classify(eig, S), classify(eig, S, measure="participation")
    assert all(m.measure == "norm" for m in norm) and all(m.measure == "participation" for m in part)
    for name in ("paper", "+flap", "+electrical", "+lag", "+all"):
        assert [m.index for _, m in select(norm, name)] == [m.index for _, m in select(part, name)]
    # the spurious Wagner modes are excluded by either measure
    p = SelectionParams()
    wagner = [m for m in part if abs(m.eigenvalue + 0.0455) < 1e-4 or abs(m.eigenvalue + 0.3) < 1e-4]
    assert len(wagner) == 4 and not any(p.is_structural(m) for m in wagner)


def test_small_amplitude_reduced_march_follows_full_march(rom16, system_at):
    """alpha(0) = 1e-4, 200 tau of BDF2 at dt 0.2 in both models.  The difference is the transient
    of the modes the basis leaves out (the impulsive start of the flow): it is the same at
    alpha(0) = 1e-3 (linear), decays, and after tau = 100 is measured at 2.9e-3 of the pitch,
    8.0e-3 of the plunge and 9.3e-3 of the voltage."""
    S = system_at(7.0)
    a0 = 1e-4
    full = march(S, 0.2, 1000, x0=S.initial_state(a0), window=1000)
    red = rom16.march(200.0, 0.2, scheme="bdf2", alpha0=a0)
    assert np.allclose(red.t, full.t)
    sel = full.t >= 100.0
    for j, got in ((1, red.q[:, 1]), (0, red.q[:, 0]), (6, red.v)):
        ref = full.y[sel, j]
        err = np.abs(got[sel] - ref).max() / np.abs(ref).max()
        assert err < (5e-3 if j == 1 else 4e-2), j


def test_flutter_cubic_by_complex_differences_equals_the_reduced_tensor(rom16):
    """harmonic.cubic_terms' direct cubic psi^H C(phi, phi, phi*), by differences along complex
    directions, equals the same combination of the real tensor C_r (phi = (V_0 - i V_1) / 2,
    psi^H = W_0 + i W_1): measured 1.4e-4 relative on 16x8, the two difference schemes' truncation
    error (third differences at h3 = 1e-2: of order h3^2 = 1e-4).  The slaved quadratic terms do not
    vanish on the flow model (16x8: 0.81 + 0.10i times the flow's part of the direct cubic)."""
    c = rom16.flutter_cubic_terms()
    a = np.array([0.5, -0.5j])
    Cz = rom16.C_r[0] + 1j * rom16.C_r[1]
    assert c.direct == pytest.approx(np.einsum("jkl,j,k,l->", Cz[:2, :2, :2], a, a, a.conj()), rel=5e-4)
    assert abs(c.slaved) > 0.1 * abs(c.flow) > 0.0


def test_the_flow_adds_its_own_cubic_terms(rom16, system_at):
    """On the flow model C_r holds more than the spring: the flow's own cubic terms are 5.2 % of
    max|C_r| on 16x8 (measured; the paper mesh in the README)."""
    spring = build_rom(system_at, 7.0, basis="paper", basis_at=7.0, cubic="spring")
    share = np.abs(rom16.C_r - spring.C_r).max() / np.abs(rom16.C_r).max()
    assert 0.01 < share < 0.1


@pytest.mark.slow  # 32x10: about 10 s on a quiet machine
def test_electrical_mode_on_32x10():
    """The transducer pole of the flow model, found from the real shift -1/(U* r) alone: the real
    mode of largest electrical participation (measured -0.14469, participation 0.773, against
    -1/(U* r) = -0.14286; every other mode <= 0.03)."""
    S = CoupledSystem(SEC, TR, EulerFlow(SEC, mach=0.10, mesh="32x10", far_field="freestream"), 7.0)
    fe = FlowEigen(S.aero, **TABLE_EIGEN)
    modes = classify(eigenpairs(S, fe.eigensolver(shifts=(complex(-S.decay_rate),))), S)
    pole = max(modes, key=lambda m: m.electrical)
    assert pole.type == "real" and pole.electrical > 0.5
    assert pole.eigenvalue.real == pytest.approx(-S.decay_rate, rel=0.03)
    assert sorted(m.electrical for m in modes)[-2] < 0.1


@pytest.mark.slow  # the paper mesh: one shift-invert eigensolve and 161 residual evaluations
def test_build_on_the_paper_mesh():
    """96x32 with the free-stream far field (the paper's basis), U* = 7.0, plunge, chi 0.2, r 1.0, the
    CLI path (build_rom's default flow eigensolver).
    Measured: flutter pair +0.02039 + 0.07526i (paper Table 4 +0.02162 +- 0.07490i, the bounds of
    tests/euler_flow/test_euler_paper_mesh.py), participation 0.755; second pair -0.04396 + 0.07658i,
    participation 0.161; max|Psi^H Phi - I| 8.2e-11; |eig(L) - lambda| 1.1e-12."""
    fl = EulerFlow(SEC, mach=0.10, mesh="96x32", far_field="freestream")
    rom = build_rom(lambda u: CoupledSystem(SEC, TR, fl, u), 7.0)
    flutter, second = (m for _, m in rom.basis.modes)
    assert flutter.eigenvalue.real == pytest.approx(0.02162, rel=0.10)
    assert flutter.eigenvalue.imag == pytest.approx(0.07490, rel=0.02)
    assert flutter.shares[0] == pytest.approx(0.91, abs=0.02)
    assert second.eigenvalue.real < 0.0 and second.dominant == "plunge"
    assert rom.basis.biorthonormality_error() < 1e-8
    lam = _retained_lambda(rom)
    assert max(np.abs(np.linalg.eigvals(rom.L) - z).min() for z in lam) < 1e-9
    # B_r is round-off: max|B_r| goes as h2^-2 (6.7e-5, 6.2e-7, 4.0e-9 at h2 = 1e-4, 1e-3, 1e-2) against
    # max|C_r| = 0.0162, so at the default h2 = 1e-3 the ratio is 3.8e-5 here (2.5e-7 at h2 = 1e-2)
    assert rom.b_over_c < 1e-4  # (the build time is measured by benchmarks/rom.py, never asserted here)


@pytest.mark.slow  # the paper mesh: two 3000-tau flow marches (about 10 minutes) and two ROM builds
def test_orbit_shape_error_does_not_depend_on_the_cycle_size():
    """Paper section 4.8 on 96x32 (the free-stream far field and the paper's basis): beta_alpha 100
    -> 6.25 makes the cycle four times larger. The full model's plunge to pitch ratio does not
    change with the size (measured 2.957 and 2.976; paper 2.893 and 2.899), and the reduced model's
    error in it stays of the same size (measured +18.3 % and +23.3 %; the paper's plunge error moves
    from +26.8 to +31.3 % over the same range), as a property of the basis, not of the cubic
    expansion, would have it: a shortcoming of the expansion would change the error about
    sixteenfold with the square of the amplitude, so a band of a factor 2 about the first error
    separates the two."""
    from analysis.runs import rom_lco, run_lco

    fl = EulerFlow(SEC, mach=0.10, mesh="96x32", far_field="freestream")
    out = {}
    for beta in (100.0, 6.25):
        sec = SEC.with_values(beta_alpha=beta)
        at = lambda u, sec=sec: CoupledSystem(sec, TR, fl, u)  # noqa: E731
        fom = run_lco(at(7.0), "bdf2", 0.2).measure
        rom = rom_lco(build_rom(at, 7.0, "paper", 7.0), "bdf2", 0.2).measure
        assert fom.status == rom.status == "settled"
        out[beta] = (fom, rom)
    (f1, r1), (f2, r2) = out[100.0], out[6.25]
    assert f2.alpha / f1.alpha == pytest.approx(4.0, rel=0.15)  # four times larger, as sqrt(100 / 6.25)
    assert f2.ratio_xi_alpha == pytest.approx(f1.ratio_xi_alpha, rel=0.015)
    e1, e2 = r1.ratio_xi_alpha / f1.ratio_xi_alpha - 1.0, r2.ratio_xi_alpha / f2.ratio_xi_alpha - 1.0
    assert e1 > 0.15  # the reduced orbit is differently shaped (paper: 3.507 against 2.893)
    assert 0.5 * e1 < e2 < 2.0 * e1  # of the same size: not the 16-fold change of a cubic truncation


@pytest.mark.slow  # three flow meshes: eigen-analyses and first-harmonic balances, about 3 minutes
def test_the_far_field_cells_decide_the_second_pair_and_the_voltage_error():
    """The mesh study (free-stream far field, docs/flow_rom_study.md): the retained second pair is a
    flow-dominated mode whose frequency the outer cells decide. With the default square far-field
    cells (2.6 b on 96x32) it sits at -0.03949 + 0.08603i (paper -0.03969 + 0.08788i) and moves by
    1.1 % to 128x48; with the same 96x32 cells but the outer ones 9.11 b deep (the geometric
    stretching's last cell) it falls to -0.04363 + 0.07686i, and the first-harmonic voltage error of
    the paper basis rises from +0.3 % to +9.5 % (128x48: -0.5 %), while the full model's
    first-harmonic cycle moves by about 1 % (alpha 0.05034 / 0.05088, v 0.07692 / 0.07620)."""
    res = {}
    for name, mesh in (("96x32", MeshParams(96, 32)), ("deep", MeshParams(96, 32, far_height=9.11)),
                       ("128x48", MeshParams(128, 48))):
        fl = EulerFlow(SEC, mach=0.10, mesh=mesh, far_field="freestream")
        rom = build_rom(lambda u, fl=fl: CoupledSystem(SEC, TR, fl, u), 7.0, "paper", 7.0)
        full, reduced = rom.first_harmonic()
        res[name] = (rom.basis.modes[1][1].eigenvalue, full, reduced.errors_pct(full))
    (s32, f32, e32), (sd, fd, ed), (s48, _, e48) = res["96x32"], res["deep"], res["128x48"]
    assert s32.imag == pytest.approx(0.08788, rel=0.03) and s48.imag == pytest.approx(s32.imag, rel=0.02)
    assert sd.imag < 0.92 * s32.imag
    assert abs(e32["v"]) < 2.0 and abs(e48["v"]) < 2.0 and ed["v"] > 7.0
    assert fd.alpha == pytest.approx(f32.alpha, rel=0.02) and fd.v == pytest.approx(f32.v, rel=0.02)


@pytest.fixture(scope="module")
def wake32():
    from euler_flow.params import FlowParams

    return EulerFlow(SEC, mesh="32x10", flow=FlowParams(far_field="wake"))


def test_the_basis_refuses_a_mode_of_the_wake_far_field(wake32):
    """With the wake far field the paper's second pair is a loop mode of the far field's wake line
    (selection.py, far-field participation): 32x10, U* 7, plunge chi 0.2 r 1.  The free stream's
    basis has no far-field states; the wake's flutter pair has a few hundredths of its participation
    there (measured 0.02) and its least damped other eligible pair most of it (measured 0.62), so the
    basis is refused in one line instead of built on it."""
    from euler_flow.params import FlowParams

    free = EulerFlow(SEC, mesh="32x10", flow=FlowParams(far_field="freestream"))
    rom = build_rom(lambda u: CoupledSystem(SEC, TR, free, u), 7.0)
    assert rom.build["basis"] == "paper"
    assert all(m.far_field == 0.0 for _, m in rom.basis.modes)
    wake = wake32
    system = CoupledSystem(SEC, TR, wake, 7.0)
    solver = wake.eigen_analysis().eigensolver(freedoms=("plunge", "pitch"))
    elig = eligible_pairs(classify(eigenpairs(system, solver), system))
    assert elig[0].far_field < 0.05 and elig[1].far_field > 0.5
    with pytest.raises(ModeSelectionError, match=r"^basis 'paper': its second mode .* of its participation in the "
                                                 r"far field's states, a mode of the boundary"):
        build_rom(lambda u: CoupledSystem(SEC, TR, wake, u), 7.0, basis="paper")


def test_the_forced_basis_on_the_wake_far_field(wake32):
    """Where the paper's basis is refused (above), the forced basis (the flutter pair and the
    system's response to the cubic spring at i omega_F, basis.with_forced_pair) is built: its one
    mode is the flutter pair, W V = I, L carries lambda_F, and the reduced transfer function from the
    spring's force to alpha equals the full model's at the shift with its slope, through the
    bordered sparse solves (measured on 32x10: 2.0e-14 and 3.3e-14 relative).  It is the basis
    'auto' (the default) names on this far field; on the free stream 'auto' is the paper's."""
    rom = build_rom(lambda u: CoupledSystem(SEC, TR, wake32, u), 7.0)
    assert rom.build["basis"] == "forced"
    b, s = rom.basis, rom.system
    (role, flutter), = b.modes
    assert role == "flutter" and flutter.far_field < 0.05
    assert b.real_form_error() < 1e-10
    assert np.abs(rom.eigenvalues() - flutter.eigenvalue).min() < 1e-10 * abs(flutter.eigenvalue)
    solve = wake32.shifted_solver(s, b.forced_shift).solve
    x = solve(s.b_nl)
    full = -x[1], -solve(x)[1]  # c^T (sigma - A)^-1 b and its slope -c^T (sigma - A)^-2 b
    eye = np.eye(b.m)
    xr = np.linalg.solve(b.forced_shift * eye - rom.L, b.W @ s.b_nl)
    red = b.V[1] @ xr, -b.V[1] @ np.linalg.solve(b.forced_shift * eye - rom.L, xr)
    assert abs(red[0] - full[0]) < 1e-9 * abs(full[0])
    assert abs(red[1] - full[1]) < 1e-8 * abs(full[1])


def test_the_forced_pair_at_the_first_harmonic_frequency_on_the_wake_far_field(wake32):
    """basis 'forced:harmonic': the forced pair at the full model's first-harmonic cycle frequency,
    by the fixed point on the reduced model (3 steps here), its solves on the continuation's centres
    (the eigensolver's structural_shifted).  That frequency equals the one the scan of the full
    model's response on factorised solves gives (rom.first_harmonic, AeroModel.shifted_solver;
    measured 4.5e-12 relative), and at it the reduced model's first-harmonic cycle is the full one:
    measured on 32x10, U* 7, 1.1e-11 relative or less in every output, against xi -0.26 %, <p>
    +0.64 % on the basis 'forced' (whose shift, the flutter pair's 0.0780, lies 3 % below the
    cycle's 0.0805 on this coarse mesh)."""
    at = lambda u: CoupledSystem(SEC, TR, wake32, u)  # noqa: E731
    rom = build_rom(at, 7.0, "forced:harmonic")
    full, reduced = rom.first_harmonic()
    assert rom.basis.forced_shift.imag == pytest.approx(full.omega, rel=2e-9)
    assert max(map(abs, reduced.errors_pct(full).values())) < 1e-5  # percent (the phase: degrees)
    full, reduced = build_rom(at, 7.0, "forced").first_harmonic()
    assert reduced.errors_pct(full)["xi"] < -0.1


def test_a_growing_forced_pair_is_refused():
    """The forced pair's poles are an interpolant's, and nothing makes them stable: on 16x6 (default
    wake far field, U* 7, where this coarse mesh's flutter pair still decays, -0.0137 + 0.0515i) one
    grows (measured +0.0384), so the basis is refused in one line; the flutter pair alone is built."""
    flow = EulerFlow(SEC, mach=0.10, mesh="16x6")
    at = lambda u: CoupledSystem(SEC, TR, flow, u)  # noqa: E731
    with pytest.raises(ModeSelectionError, match=r"^basis 'forced': the forced pair has the growing pole \+0\.03"):
        build_rom(at, 7.0)
    assert build_rom(at, 7.0, "pairs:1").m == 2


@pytest.mark.slow  # the paper mesh: one 3000-tau flow march (3 to 6 minutes) and the ROM build
def test_the_forced_basis_on_the_paper_mesh():
    """96x32 with the default (wake) far field, U* 7, plunge, chi 0.2, r 1, beta 100, BDF2 dt 0.2 on
    both models, the basis 'auto' names (forced, built at 7): the reduced cycle against the full one.
    Measured: alpha +1.1, xi -4.7, v -0.2, <p> +3.2, period +0.6 %, phase of xi on alpha +1.2 deg (the
    free stream's paper basis: +5.1, +24.2, +2.9, +5.7, -0.04 %, +27 deg; docs/flow_rom_study.md)."""
    from analysis.runs import rom_lco, run_lco

    fl = EulerFlow(SEC, mach=0.10, mesh="96x32")
    at = lambda u: CoupledSystem(SEC, TR, fl, u)  # noqa: E731
    rom = build_rom(at, 7.0)
    assert rom.build["basis"] == "forced"
    f = run_lco(at(7.0), "bdf2", 0.2).measure
    r = rom_lco(rom, "bdf2", 0.2).measure
    assert f.status == r.status == "settled"
    assert abs(r.alpha / f.alpha - 1.0) < 0.03
    assert abs(r.xi / f.xi - 1.0) < 0.08
    assert abs(r.v / f.v - 1.0) < 0.03
    assert abs(r.power / f.power - 1.0) < 0.06
    assert abs(r.period / f.period - 1.0) < 0.02
    assert abs(r.phase_xi_alpha_deg - f.phase_xi_alpha_deg) < 5.0


@pytest.mark.slow  # the paper mesh: one 3000-tau flow march at U* 8 (3 to 6 minutes) and the ROM build
def test_the_forced_pair_at_the_first_harmonic_frequency_on_the_paper_mesh():
    """96x32 with the default (wake) far field, U* 8, plunge, chi 0.2, r 1, beta 100, BDF2 dt 0.2 on
    both models, the basis 'forced:harmonic' built at 8: the reduced cycle against the full one.
    Measured: alpha +1.31, xi +2.47, v -5.71, <p> -4.54, period +2.05 %, phase +5.0 deg, where the
    basis 'forced' gives +1.8, -11.4, +1.4, +16.5 % (docs/flow_rom_study.md)."""
    from analysis.runs import rom_lco, run_lco

    fl = EulerFlow(SEC, mach=0.10, mesh="96x32")
    at = lambda u: CoupledSystem(SEC, TR, fl, u)  # noqa: E731
    f = run_lco(at(8.0), "bdf2", 0.2).measure
    r = rom_lco(build_rom(at, 8.0, "forced:harmonic"), "bdf2", 0.2).measure
    assert f.status == r.status == "settled"
    assert abs(r.alpha / f.alpha - 1.0) < 0.03
    assert abs(r.xi / f.xi - 1.0) < 0.05
    assert abs(r.v / f.v - 1.0) < 0.08
    assert abs(r.power / f.power - 1.0) < 0.07
