"""Rung 2 (steady flow): convergence, zero lift at zero incidence, lift slope against thin-aerofoil
theory with the Prandtl-Glauert and thickness corrections, the sign of every load against strip
theory, and the on-disk cache."""
import math

import numpy as np
import pytest

from aero_struct import SectionParams, StripTheory
from aero_struct.section import normalisation
from euler_flow import EulerFlow
from euler_flow.params import FlowParams

SEC = SectionParams()


def theory_lift_slope(mach, t=0.12):
    """2 pi (1 + 0.77 t/c) / sqrt(1 - M^2): inviscid NACA 00xx, Prandtl-Glauert corrected."""
    return 2 * math.pi * (1 + 0.77 * t) / math.sqrt(1 - mach**2)


def drag(fl):
    """F_x = -sum (p - p_inf) S_x over the wall (spurious drag coefficient per chord)."""
    from euler_flow.residual import wall_pressure

    g = fl.g0
    pw = wall_pressure(fl.w_s, fl.ni, fl.ncj, fl.flow.gamma)
    return float(-((pw - fl.flow.p_inf) * g.Sjx[:, 0]).sum())


@pytest.fixture(scope="module")
def flow64():
    """The free-stream far field: these tests, and the figures they quote, are of the cells alone
    (the wake far field's tests are below)."""
    return EulerFlow(SEC, mach=0.10, mesh="64x24", far_field="freestream")


def test_zero_lift_at_zero_incidence(flow64):
    f = flow64.loads_vw(flow64.w_s, np.zeros(3))
    # symmetric section, symmetric mesh, converged to ||V R|| <= 1e-12 ||V R_0||: loads vanish to round-off
    # against the pressure scale p_inf = 71.4 over the chord
    assert np.abs(f).max() < 1e-11
    assert flow64.rhs(flow64.w_s, np.zeros(3), np.zeros(3)).dtype == float


def test_steady_state_converged(flow64):
    fl = flow64
    R = fl.rhs(fl.w_s, np.zeros(3), np.zeros(3))
    Vc = np.repeat(fl.g0.V.ravel(), 4)
    # net cell flux against the flux scale p_inf |S| (|S| <= 6 at the far field)
    assert np.abs(Vc * R).max() < 1e-9
    assert fl.steady_iterations < 15  # Newton converges quadratically from the freestream


def test_lift_slope_against_thin_aerofoil_theory(flow64):
    """64x24, M = 0.1: C_L_alpha = 6.843 against 6.898 from 2 pi (1 + 0.77 t/c)/sqrt(1 - M^2).

    The thickness factor 1 + 0.77 t/c is itself an approximation (about 1 %); the discretisation
    error of 64x24 is below 1 % and falls on refinement (32x10: 6.60, 64x24: 6.84, 96x32: 6.89).
    """
    cla = -flow64.steady_load_slopes()[0]
    assert cla == pytest.approx(theory_lift_slope(0.10), rel=0.015)
    assert abs(drag(flow64)) < 0.01  # spurious (numerical) drag of the scalar dissipation at M = 0.1


def test_far_cells_converge_to_the_round_off_of_their_fluxes():
    """A far field at 3000 b: the outer cells' net flux stops near 1e-11 ||V R_inf||, above the
    tolerance 1e-12, yet at 7 eps times the size of the fluxes that cancel in it: converged (the
    test that compared with 1e-12 alone refused 96x44 at 320 b at 2.0e-12)."""
    from euler_flow.residual import flux_magnitude, residual
    from euler_flow.steady import ROUNDOFF, steady_state

    fl = EulerFlow(SEC, mach=0.10, mesh="32x12:radius=3000", far_field="freestream", use_cache=False)
    g, fp = fl.g0, fl.flow
    Vc = np.repeat(g.V.ravel(), 4)
    res = steady_state(g, fp, fl.cj, fl.flow_perm)
    assert res.iterations < 10
    r_inf = np.abs(Vc * residual(np.tile(np.array(fp.w_inf), fl.mesh.n_cells), g, fp)).max()
    VR = np.abs(Vc * residual(res.w, g, fp))
    assert VR.max() > 1e-12 * r_inf  # the plain tolerance is out of reach ...
    assert np.all(VR <= ROUNDOFF * np.finfo(float).eps * flux_magnitude(res.w, g, fp))  # ... round-off is not
    assert np.abs(fl.loads_vw(res.w, np.zeros(3))).max() < 1e-10  # zero lift and moments at zero incidence


def test_vortex_far_field_removes_the_radius_dependence_of_the_lift_slope():
    """32-cell meshes with the wall spacing held (first 0.01 b, square outer cells) at 20, 80 and
    320 b: the free-stream far field's lift slope moves by 0.9 % (6.752, 6.794, 6.815), the point
    vortex's by 0.17 % (6.807, 6.811, 6.819), what is left being the mesh (the rings added outward)."""
    slopes = {}
    for far_field in ("freestream", "vortex"):
        flow = FlowParams(mach=0.10, far_field=far_field)
        slopes[far_field] = [-EulerFlow(SEC, mesh=f"32x{nj}:radius={r}:first=0.01", flow=flow).steady_load_slopes()[0]
                             for r, nj in ((20, 16), (80, 20), (320, 24))]
    spread = {k: (max(v) - min(v)) / v[-1] for k, v in slopes.items()}
    assert spread["freestream"] > 0.006
    assert spread["vortex"] < 0.25 * spread["freestream"]
    # both tend to the same limit: at 320 b they differ by less than a quarter of the 20 b difference
    vortex, free = slopes["vortex"], slopes["freestream"]
    assert abs(vortex[-1] - free[-1]) < 0.25 * abs(vortex[0] - free[0])


def test_nonlinear_incidence_matches_linear_slope():
    """A steady state converged on a mesh pitched by 0.005 rad gives the linearised load slopes."""
    fl = EulerFlow(SEC, mach=0.10, mesh="32x10", far_field="freestream")
    from euler_flow.steady import steady_state

    a = 0.005
    g = fl.mm.geometry(np.array([0.0, a, 0.0]), np.zeros(3))
    res = steady_state(g, fl.flow, fl.cj, fl.flow_perm, w0=fl.w_s)
    from euler_flow.residual import virtual_work_loads

    f = virtual_work_loads(res.w, g, fl.flow) / a
    lin = fl.steady_load_slopes()
    # the loads are odd in alpha at zero incidence: the difference is O(alpha^2) relative
    assert np.allclose(f, lin, rtol=1e-3, atol=1e-3 * abs(lin[0]))


def test_load_signs_against_strip_theory(flow64):
    """Slow pitch: Euler and strip theory agree on the sign of the plunge (lift up: f_xi < 0) and
    hinge (trailing edge pushed up: f_delta < 0) loads; the lift ratio is the thickness and
    compressibility factor (1 + 0.77 t/c)/sqrt(1 - M^2) = 1.098 to discretisation error."""
    euler = flow64.steady_load_slopes() * np.diag(normalisation(SEC)) / (math.pi * SEC.mu)
    st = StripTheory(SEC)
    q = np.array([0.0, 1.0, 0.0])
    wag = np.zeros(st.n)
    for k, e in enumerate((0.0455, 0.3)):
        wag[k:6:2] = q / e  # steady Wagner states
    strip = -st.structural_terms()[2] @ q + st.loads(wag, q, 0 * q)
    assert np.sign(euler[0]) == np.sign(strip[0]) == -1
    assert np.sign(euler[2]) == np.sign(strip[2]) == -1
    assert euler[0] / strip[0] == pytest.approx((1 + 0.77 * 0.12) / math.sqrt(1 - 0.01), rel=0.015)
    # normalisation: f_xi = -C_L/(pi mu) with C_L per rho U^2 b
    assert strip[0] == pytest.approx(-2 * math.pi / (math.pi * SEC.mu))


def test_cache_round_trip(tmp_path, monkeypatch):
    monkeypatch.setenv("AEROHARVEST_CACHE", str(tmp_path))
    a = EulerFlow(SEC, mach=0.2, mesh="16x6", far_field="freestream")
    assert not a.from_cache
    b = EulerFlow(SEC, mach=0.2, mesh="16x6", far_field="freestream")
    assert b.from_cache and np.array_equal(a.w_s, b.w_s)
    ba, bb = a.jacobian_blocks(a.w_s, np.zeros(3), np.zeros(3)), b.jacobian_blocks(b.w_s, np.zeros(3), np.zeros(3))
    assert (ba["R_w"] != bb["R_w"]).nnz == 0 and np.array_equal(ba["R_q"], bb["R_q"])
    # another Mach number or another section geometry is another entry
    assert EulerFlow(SEC, mach=0.3, mesh="16x6", far_field="freestream").fingerprint != a.fingerprint
    other = EulerFlow(SEC.with_values(a_h=-0.4), mach=0.2, mesh="16x6", far_field="freestream")
    assert other.fingerprint != a.fingerprint
    assert EulerFlow(SEC, mach=0.2, mesh="16x6").fingerprint != a.fingerprint  # the default far field, the wake
    assert len(list((tmp_path / "euler_flow").glob("*.npz"))) == 4
    # the cached flow block equals a fresh coloured complex-step evaluation at the equilibrium
    fresh = b.cj.flow_jacobian(b.w_s, b.g0, b.flow)
    assert (fresh != bb["R_w"]).nnz == 0


@pytest.mark.slow
def test_lift_slope_paper_mesh():
    """96x32, M = 0.1, the default (wake) far field: C_L_alpha within 0.5 % of 2 pi (1 + 0.77 t/c)/sqrt(1 - M^2)
    (measured +0.38 %, the R -> infinity slope's +0.39 %; the free stream's, which the radius lowers, -0.08 %)."""
    fl = EulerFlow(SEC, mach=0.10, mesh="96x32")
    cla = -fl.steady_load_slopes()[0]
    assert cla == pytest.approx(theory_lift_slope(0.10), rel=0.005)
    assert np.abs(fl.loads_vw(fl.w_s, np.zeros(3))).max() < 1e-11


def test_wake_line_carries_the_circulation_history():
    """The wake states follow Gamma(tau - (xi - x_s)/U): at the flutter frequency 0.086 their
    harmonic response is within 1 % in amplitude and 0.02 rad in phase of the exact delay out to
    twice the radius (second-order upwind, 1 b cells; measured 0.4 % and 0.016 rad), the bound
    vortex it gives within 0.5 % of Gamma itself (measured 0.25 %, 2.5e-4 rad), and the line is stable."""
    from euler_flow.farfield import WakeLine

    line = WakeLine(radius=40.0, far_height=2.62, x_start=1.56)
    lam = 0.086j
    g = np.linalg.solve(lam * np.eye(line.n) - line.D, line.e)
    exact = np.exp(-lam * (line.xi - line.x_start))
    near = np.flatnonzero(line.xi < 80.0)
    assert np.abs(np.abs(g[near]) - 1.0).max() < 0.01
    assert np.abs(np.angle(g[near] / exact[near])).max() < 0.02
    assert abs((line.S @ g)[0] - 1.0) < 0.005
    # the mean follows slowly: at the flutter frequency it moves by 1/|1 + i omega T| (8e-3)
    assert abs(g[-1]) == pytest.approx(1.0 / abs(1.0 + lam * line.MEAN_TIME), rel=0.01)
    lam_D = np.linalg.eigvals(line.D).real
    assert lam_D.max() == pytest.approx(-1.0 / line.MEAN_TIME) and np.sort(lam_D)[-2] < -1.0  # one slow mode
    # a steady circulation leaves every value at Gamma and no wake vortex
    s = line.S @ np.ones(line.n)
    assert np.allclose(line.D @ np.ones(line.n) + line.e, 0.0) and s[0] == 1.0 and np.abs(s[1:]).max() < 1e-15


def test_wake_reference_pressure_is_the_unsteady_bernoulli_of_its_vortices():
    """The wake far field's pressure is -rho (d/dtau + d/dx) phi of its own vortex system: the bound
    vortex's velocity and the potential rate of the vortex entering the line (WakeLine.potential_rate)
    stand for the sum over every vortex, phi_t = -sum_j s_j' theta_j / (2 pi) plus u.  Harmonic wake at
    the flutter frequency on the 40 b line, points of the upper half of the far-field circle from 45 to
    165 degrees (clear of the sheet and of the angles' cut, up to a constant: the line's end adds one):
    within 5 % of the variation of (d/dtau + d/dx) phi (measured 3.4 %; without the potential rate
    17 %, and with its sign reversed worse still)."""
    import types

    from euler_flow.farfield import WakeLine, induced

    fp = FlowParams(mach=0.10, far_field="wake")
    line = WakeLine(radius=40.0, far_height=2.62, x_start=1.56)
    lam = 0.0865j
    gw = np.linalg.solve(lam * np.eye(line.n) - line.D, line.e)  # the response to Gamma = exp(lam tau)
    s = line.S @ gw
    xs = np.concatenate([[-0.5], line.xi, [line.x_end]])
    ang = np.radians(np.arange(45.0, 166.0, 5.0))
    px, py = 40.0 * np.cos(ang), 40.0 * np.sin(ang)
    theta = np.arctan2(fp.prandtl_glauert() * py[:, None], px[:, None] - xs[None, :])
    delta = np.r_[0.0, np.full(line.n, line.delta)]
    u = induced(s[None, :], px[:, None] - xs[None, :], py[:, None], fp, delta)[0].sum(1)
    exact = (lam * s * (-theta / (2 * np.pi))).sum(1) + u
    ub = induced(s[0], px + 0.5, py, fp)[0]
    rate = line.potential_rate(gw, px, py, types.SimpleNamespace(vortex_x=(-0.5, 0.0)), fp)

    def off(model):
        d = exact - model
        return np.abs(d - d.mean()).max() / np.abs(exact - exact.mean()).max()

    assert off(ub + rate) < 0.05
    assert off(ub) > 0.12 and off(ub - rate) > off(ub)


def test_wake_far_field_equilibrium_is_the_vortex_one():
    """In steady flow the wake carries no vortex: the equilibrium is the point-vortex far field's."""
    vortex = EulerFlow(SEC, mesh="32x10", flow=FlowParams(far_field="vortex"), use_cache=False)
    wake = EulerFlow(SEC, mesh="32x10", flow=FlowParams(far_field="wake"), use_cache=False)
    assert np.array_equal(wake.w_s[: wake.nc], vortex.w_s)
    assert np.all(wake.w_s[wake.nc:] == wake.w_s[-1])
    # and its lift slope nearly: a steady change of circulation moves every wake value and the mean
    # alike, to the contour's circulation where the vortex far field takes the lift's (Kutta-Joukowski,
    # test_bound_circulation_is_the_lift_s_in_steady_flow; measured 2.9e-4 apart on 32x10, 2.4e-7 on 64x24)
    assert wake.steady_load_slopes() == pytest.approx(vortex.steady_load_slopes(), rel=1e-3)
    R = wake.rhs(wake.w_s, np.zeros(3), np.zeros(3))
    # equal to round-off: the wake values equal Gamma(w) to the last place, so its vortices are zero to
    # ~1e-17 (measured 8.4e-15 on a converged residual of 7.8e-12)
    np.testing.assert_allclose(R[: wake.nc], vortex.rhs(vortex.w_s, np.zeros(3), np.zeros(3)), rtol=0, atol=1e-13)
    assert np.abs(R[wake.nc:]).max() < 1e-14


def test_bound_circulation_is_the_lift_s_in_steady_flow():
    """Kutta-Joukowski and Stokes: in the steady response to incidence the circulation around the
    section (jacobian.bound_circulation, the wake far field's inflow) equals the lift's, F_y / (rho U b),
    and does not depend on the contour.  64x24, M 0.1: on the model's contour (0.61 b behind the
    trailing edge) within 0.2 % (measured 0.04 %); on every contour from 0.25 b to 20 b within 1.5 %
    (measured 0.989 to 1.0066: the discretisation's, tighter on 96x32, 0.993 to 1.003).  Nearer
    the wall the first cells' tangential velocity is the scheme's (0.85 at 0.004 b), so the
    contour keeps away from it."""
    from euler_flow.jacobian import bound_circulation, bound_circulation_w, circulation_w

    vortex = EulerFlow(SEC, mesh="64x24", flow=FlowParams(far_field="vortex"))
    wake = EulerFlow(SEC, mesh="64x24", flow=FlowParams(far_field="wake"))
    b = vortex._blocks0
    dw = vortex.flow_factor(b["R_w"].tocsc()).solve(-b["R_q"][:, 1])  # per radian of incidence
    lift = (circulation_w(vortex.w_s, vortex.g0, vortex.flow) @ dw)[0]
    x_behind = vortex.mm.x0[0, :, 0] - 1.0
    ratio = {j: (bound_circulation_w(vortex.w_s, vortex.g0, j) @ dw)[0] / lift for j in range(1, vortex.ncj)}
    assert x_behind[wake.contour] >= 0.5 > x_behind[wake.contour - 1]
    assert ratio[wake.contour] == pytest.approx(1.0, abs=0.002)
    assert all(abs(r - 1.0) < 0.015 for j, r in ratio.items() if 0.25 <= x_behind[j] <= 20.0)
    assert abs(ratio[1] - 1.0) > 0.1  # the contour on the first cells would not do
    # the symmetric section at zero incidence carries none
    assert abs(bound_circulation(vortex.w_s, vortex.g0, wake.contour)) < 1e-12
