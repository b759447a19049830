"""Rung 7 on the flow model without ROS: the flow partition's interface Jacobian and the window
solved by interface Newton (aero_struct.cosim, acceleration "newton")."""
import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, Transducer
from aero_struct.cosim import NEWTON_TOL, FlowPartition, StructurePartition, run_in_process
from aero_struct.integrate import Newton
from euler_flow.march import march

SEC = SectionParams()
TR = Transducer("plunge", 0.2, 1.0)
DT, N = 0.2, 500  # 100 tau of the growth from alpha(0) = 0.01


def partitions(flow, rtol):
    st = StructurePartition(SEC, TR, 7.0, flow.structural_terms(), DT, 0.01)
    return st, FlowPartition(flow, DT, Newton(flow.flow_factor, rtol=rtol, atol=1e-15, max_iter=40))


def test_interface_jacobian_is_the_derivative_of_the_flow_step(flow16):
    st, fp = partitions(flow16, 1e-14)
    run_in_process(st, fp, 50, "implicit", "newton", tol=NEWTON_TOL)
    m = st.stepper.predictor()[0:6]
    fp.newton.lu = None  # a factor made at this window's start, so that dL/dm is this step's own
    w, _, _, _ = fp.trial(m[:3], m[3:])
    J, dW = fp.interface_jacobian(w, m[:3], m[3:])
    h = 1e-6
    fd = np.empty((3, 6))
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        fd[:, k] = (fp.trial(*np.split(m + e, 2))[1] - fp.trial(*np.split(m - e, 2))[1]) / (2.0 * h)
    # central differences of the converged step: O(h^2) and 1e-14 / h of Newton's tolerance; the
    # factor's linearisation point is the step's predictor, within 1e-7 of its solution (measured 1.4e-8)
    np.testing.assert_allclose(J, fd, rtol=0, atol=1e-6 * np.abs(fd).max())
    assert np.abs(fd[:, 0]).max() < 1e-9  # plunge itself moves nothing: only its rate does


@pytest.mark.parametrize("rtol", [1e-8, 1e-12])
def test_interface_newton_equals_the_monolithic_march(flow16, rtol):
    ref = march(CoupledSystem(SEC, TR, flow16, 7.0), DT, N, window=N, rtol=rtol)
    st, fp = partitions(flow16, rtol)
    states, its = run_in_process(st, fp, N, "implicit", "newton", tol=NEWTON_TOL)
    diff = np.abs(states - ref.y).max() / np.abs(ref.y).max()
    # both solve the monolithic BDF2 equations to Newton's tolerance: the difference is that tolerance
    # grown by the flutter over 100 tau (measured 2.5e-6 at rtol 1e-8, 4.5e-9 at 1e-12; IQN-ILS at an
    # interface tolerance of 1e-10 gives 1.3e-6 and 4.3e-9)
    assert diff < (1e-5 if rtol == 1e-8 else 2e-8)
    assert its.max() <= 2  # measured 1.82 a window on 16x6, against IQN-ILS's 2.6 to 2.8
    assert fp.interface_jacobians == fp.newton.stats["factorisations"]  # one per factorisation


def test_the_flow_partition_restored_from_its_checkpoint_continues_bit_for_bit(flow16, tmp_path):
    """The flow partition's checkpoint (its pending trial, Newton's state, the kept factors rebuilt
    from their points, the interface Jacobians from theirs) continues the run bit for bit.  Newton
    at 4 iterations and a start at alpha 0.15, U* 10, so that it refactorises often, keeps several
    factors and, after the checkpoint, changes to another kept one (measured: factorisations at
    windows 30 and 95, 6 kept, the library's choice moving from the sixth to the fifth at window 200)."""
    from aero_struct.checkpoint import read_npz, write_npz
    from aero_struct.cosim import make_accelerator, run_windows

    def fresh():
        return (StructurePartition(SEC, TR, 10.0, flow16.structural_terms(), DT, 0.15),
                FlowPartition(flow16, DT, Newton(flow16.flow_factor, rtol=1e-8, atol=1e-15, max_iter=4)))

    def started():
        st, fp = fresh()
        st.start(fp.start(st.s[0:3], st.s[3:6]))
        return st, fp

    st, fp = started()
    whole, _, _ = run_windows(st, fp, 250, make_accelerator("newton"), "implicit", NEWTON_TOL)
    made = fp.newton.stats["factorisations"]
    st, fp = started()
    first, _, shift = run_windows(st, fp, 150, make_accelerator("newton"), "implicit", NEWTON_TOL)
    chosen = fp.library.current
    assert len(fp.library.kept) >= 5  # the library is part of what is restored
    write_npz(tmp_path / "s.npz", **st.checkpoint())
    write_npz(tmp_path / "f.npz", **fp.checkpoint())
    st, fp = fresh()
    st.restore(read_npz(tmp_path / "s.npz"))
    fp.restore(read_npz(tmp_path / "f.npz"))
    rest, _, _ = run_windows(st, fp, 100, make_accelerator("newton"), "implicit", NEWTON_TOL, shift=shift)
    assert fp.library.current != chosen  # the restored library chose another kept factor
    assert np.array_equal(np.vstack([first, rest]), whole)
    assert fp.newton.stats["factorisations"] == made  # the restored factors are not counted again
