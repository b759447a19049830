"""Rung 2-3, the flow model's gust by the field-velocity method (euler_flow.geometry): a uniform
gust is a plunge velocity to the bit (Galilean equivalence), a zero gust changes nothing, and the
held aerofoil's lift after a sharp-edged gust follows the Kussner function."""
import numpy as np
import pytest

from aero_struct import SectionParams
from aero_struct.gust import parse_gust
from aero_struct.integrate import march_bdf2
from aero_struct.strip import KUSSNER_EPS, KUSSNER_PSI
from euler_flow import EulerFlow

SEC = SectionParams()
Z = np.zeros(3)


def test_a_uniform_gust_is_a_plunge_velocity_to_the_bit():
    """w_G/U = 0.003 everywhere (a step that reached every node) gives the residual of the section
    plunging down at xi' = 0.003 without a gust, exactly: the same relative velocity at every face."""
    flow = EulerFlow(SEC, mesh="16x6", gust=parse_gust("step:amp=0.003"))
    gusty = flow.rhs(flow.w_s, Z, Z, 100.0)  # the front is past every node (the far field ends at x = 40)
    plunging = flow.rhs(flow.w_s, Z, np.array([0.003, 0.0, 0.0]), -100.0)  # the front beyond every node
    assert np.array_equal(gusty, plunging) and np.abs(gusty).max() > 1.0


def test_a_zero_gust_changes_nothing():
    calm = EulerFlow(SEC, mesh="16x6")
    zero = EulerFlow(SEC, mesh="16x6", gust=parse_gust("1-cos:amp=0,length=20"))
    w = calm.w_s * (1.0 + 1e-3 * np.sin(np.arange(calm.n)))
    for tau in (0.0, 7.3):
        assert np.array_equal(zero.rhs(w, Z, np.array([0.01, -0.02, 0.0]), tau),
                              calm.rhs(w, Z, np.array([0.01, -0.02, 0.0]), tau))


def kussner_error(mesh: str) -> float:
    """The held aerofoil, a sharp-edged gust of 0.001 reaching the leading edge at tau 1, BDF2 at
    dt 0.05 over 30 tau: the largest |C_L / (C_L,alpha w0) - phi_K(s)| over s = 5..29 semichords,
    with C_L,alpha the model's own steady lift slope and phi_K the two-lag Kussner function."""
    w0, t0, dt = 1e-3, 1.0, 0.05
    flow = EulerFlow(SEC, mesh=mesh, gust=parse_gust(f"step:amp={w0},start={t0}"))
    R_w = flow.jacobian_blocks(flow.w_s, Z, Z)["R_w"]
    base = flow.loads_vw(flow.w_s, Z)[0]
    res = march_bdf2(lambda w, tau: flow.rhs(w, Z, Z, tau), lambda w: R_w, flow.w_s, dt, int(round(30.0 / dt)),
                     record=lambda w: base - flow.loads_vw(w, Z)[0], factor=flow.flow_factor, **flow.newton_options)
    s = res.t - t0
    phi = 1.0 - sum(p * np.exp(-e * s) for p, e in zip(KUSSNER_PSI, KUSSNER_EPS))
    cl = res.y / (-flow.steady_load_slopes()[0] * w0)
    late = (s >= 5.0) & (s <= 29.0)
    assert abs(cl[np.argmin(np.abs(s + 0.5))]) < 0.01  # the front half a semichord upstream: under 1 %
    return float(np.abs(cl[late] - phi[late]).max())


def test_the_lift_after_a_sharp_edged_gust_follows_the_kussner_function():
    """64x24, M 0.1: within 5 % of the final lift from s = 5 on (measured 3.8 %: the compressible
    response starts with a finite lift, 0.21 at s = 0.5, where Kussner's starts from 0, and the
    circulation approaches its final value slower than the two-lag fit)."""
    assert kussner_error("64x24") <= 0.05


@pytest.mark.slow
def test_the_kussner_function_on_the_paper_mesh():
    """96x32: within 5 % from s = 5 on (measured 4.5 %)."""
    assert kussner_error("96x32") <= 0.05


def test_the_free_section_s_response_to_a_1_cos_gust_converges_at_second_order():
    """32x10, U* 6 (below the boundary), plunge chi 0.2 r 1, the section at rest, a 1-cos gust of
    0.01 over 20 b from tau 5: the state at tau 40 from BDF2 at dt 0.4, 0.2, 0.1, 0.05; the
    differences of successive halvings fall by 4 (measured 4.01 and 4.13)."""
    from aero_struct import CoupledSystem, Transducer
    from euler_flow.march import march

    flow = EulerFlow(SEC, mesh="32x10", gust=parse_gust("1-cos:amp=0.01,length=20,start=5"))
    system = CoupledSystem(SEC, Transducer("plunge", 0.2, 1.0), flow, 6.0)
    q = [march(system, dt, int(round(40.0 / dt)), x0=system.equilibrium()).x[0:3] for dt in (0.4, 0.2, 0.1, 0.05)]
    d = [np.abs(a - b).max() for a, b in zip(q, q[1:])]
    assert abs(q[-1][0]) > 1e-2  # the gust moved the section
    assert 3.5 < d[0] / d[1] < 4.5 and 3.5 < d[1] / d[2] < 4.5, d
