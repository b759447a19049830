"""Rung 7 without ROS: a converged implicit window equals the monolithic BDF2 step."""
import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer
from aero_struct.cosim import (
    NEWTON_TOL,
    CouplingError,
    FlowPartition,
    StructurePartition,
    interface_residual,
    run_in_process,
)
from aero_struct.integrate import march_bdf2

SEC = SectionParams()
TR = Transducer("plunge", 0.2, 1.0)
AERO = StripTheory(SEC)
DT, N = 0.2, 600  # 120 tau: through the growth, past the start-up


def partitioned(coupling, accel, tol=1e-10, max_iterations=50, n=N):
    st = StructurePartition(SEC, TR, 7.0, AERO.structural_terms(), DT, 0.01)
    return run_in_process(st, FlowPartition(AERO, DT), n, coupling, accel, tol, max_iterations)


@pytest.fixture(scope="module")
def monolithic():
    s = CoupledSystem(SEC, TR, AERO, 7.0)
    res = march_bdf2(s.F, s.jacobian, s.initial_state(), DT, N)
    return res.y[:, s.structure_indices()]


@pytest.mark.parametrize("accel", ["none", "aitken", "iqn-ils"])
def test_implicit_coupling_equals_the_monolithic_march(monolithic, accel):
    states, its = partitioned("implicit", accel)
    # both solve the same BDF2 equations: over the first windows they agree to round-off
    np.testing.assert_allclose(states[:50], monolithic[:50], rtol=0, atol=1e-15)
    # later the Newton and interface tolerances (1e-10 relative per window) are amplified by the flutter
    # growth e^(0.02 x 120) ~ 11 over the run: measured 1e-9 on states of 0.12
    np.testing.assert_allclose(states, monolithic, rtol=0, atol=1e-8)
    assert its.max() <= 4


def test_iqn_ils_reuse_needs_two_exchanges_per_window():
    _, plain = partitioned("implicit", "none")
    _, iqn = partitioned("implicit", "iqn-ils")
    assert plain.mean() > 2.5  # extrapolated loads, then two contractions to 1e-10
    assert iqn.mean() < 2.1  # the reused quasi-Newton columns make the first update converge


def test_explicit_coupling_is_second_order_in_dt():
    """One exchange per window with the loads extrapolated linearly from the last two windows: a load
    error of O(dt^2) over each window, O(dt^3) in the state, so O(dt^2) over a fixed horizon.  Measured
    against the monolithic march at the same dt over 120 tau: 7.9e-5, 2.0e-5, 5.0e-6 at dt 0.2, 0.1,
    0.05 (states of 0.12), observed orders 1.992 and 1.996."""
    errors = []
    for dt in (0.2, 0.1, 0.05):
        n = int(round(120.0 / dt))
        s = CoupledSystem(SEC, TR, AERO, 7.0)
        mono = march_bdf2(s.F, s.jacobian, s.initial_state(), dt, n).y[:, s.structure_indices()]
        st = StructurePartition(SEC, TR, 7.0, AERO.structural_terms(), dt, 0.01)
        states, its = run_in_process(st, FlowPartition(AERO, dt), n, "explicit", "none")
        assert np.all(its == 1)
        errors.append(np.abs(states - mono).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(orders, 2.0, atol=0.05)


def test_an_unconverged_window_is_an_error():
    with pytest.raises(CouplingError, match="did not converge"):
        partitioned("implicit", "none", tol=1e-30, max_iterations=3, n=5)


def test_interface_residual_is_relative_with_a_floor():
    assert interface_residual(np.array([1.0, 0, 0]), np.array([1.0, 0, 1e-3])) == pytest.approx(1e-3, rel=1e-6)
    assert interface_residual(np.zeros(3), np.zeros(3)) == 0.0


def test_interface_newton_on_strip_theory_is_the_monolithic_march_in_one_exchange(monolithic):
    """The strip-theory flow is linear, so its interface Jacobian is exact: the linearised loads of
    the accepted motion are its loads, and the window is the monolithic BDF2 step."""
    states, its = partitioned("implicit", "newton", tol=NEWTON_TOL)
    np.testing.assert_allclose(states, monolithic, rtol=0, atol=1e-13)  # measured 2.2e-14 on states of 0.12
    # the cubic motion predictor's error is O(dt^4): one exchange a window but where the loads pass
    # near zero, whose relative change is then large (measured 6 of 600 windows with two)
    assert its.max() == 2 and its.mean() < 1.02


def test_interface_newton_refuses_an_iteration_limit_it_cannot_meet():
    with pytest.raises(CouplingError, match="predicted change"):
        partitioned("implicit", "newton", tol=1e-300, max_iterations=2)


@pytest.mark.parametrize("accel", ["newton", "iqn-ils"])
def test_partitions_restored_from_their_checkpoints_continue_bit_for_bit(tmp_path, accel):
    """The checkpoints of both partitions and the accelerator, through their files, continue the run
    as if it had not stopped (the resume of flow_node and structure_node)."""
    from aero_struct.checkpoint import read_npz, write_npz
    from aero_struct.cosim import default_tol, make_accelerator, run_windows

    def fresh():
        return StructurePartition(SEC, TR, 7.0, AERO.structural_terms(), DT, 0.01), FlowPartition(AERO, DT)

    args = ("implicit", default_tol(accel))
    st, fp = fresh()
    st.start(fp.start(st.s[0:3], st.s[3:6]))
    whole, _, _ = run_windows(st, fp, 300, make_accelerator(accel), *args)
    st, fp = fresh()
    st.start(fp.start(st.s[0:3], st.s[3:6]))
    acc = make_accelerator(accel)
    first, _, shift = run_windows(st, fp, 137, acc, *args)
    write_npz(tmp_path / "s.npz", **st.checkpoint(), **acc.state())
    write_npz(tmp_path / "f.npz", **fp.checkpoint())
    st, fp = fresh()
    acc = make_accelerator(accel)
    st.restore(read_npz(tmp_path / "s.npz"))
    acc.restore(read_npz(tmp_path / "s.npz"))
    fp.restore(read_npz(tmp_path / "f.npz"))
    rest, _, _ = run_windows(st, fp, 163, acc, *args, shift=shift)
    assert np.array_equal(np.vstack([first, rest]), whole)
