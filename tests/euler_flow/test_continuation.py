"""Rung 4: the coupled flow model's eigenpairs continued from the baseline's (euler_flow.continuation)
against the dense spectrum on a tiny mesh, a cell's result independent of the cells before it, and
the reduced model on continued modes against the one on the Arnoldi path (or falling back to it)."""
import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, Transducer
from euler_flow import EulerFlow
from euler_flow import continuation as cont
from euler_flow.modes import TABLE_EIGEN
from euler_flow.spectrum import FlowEigen
from harvester_rom import build_rom

SEC = SectionParams()
PAIRS = ("plunge", "pitch")


@pytest.fixture(scope="module")
def flow32():
    """The free-stream far field: continuation follows the paper's pairs, which the wake far field's
    spectrum does not have (the forced basis needs none: tests/harvester_rom)."""
    return EulerFlow(SEC, mach=0.10, mesh="32x10", far_field="freestream")


def test_continued_modes_are_eigenpairs_of_the_coupled_jacobian(flow16):
    """Each continued mode, all of them and the pole, is an eigenvalue of the dense coupled Jacobian
    with its right and left eigenvectors (J x = lambda x, p^H J = lambda p^H) to round-off of the
    Krylov forms."""
    ref = cont.reference(flow16, SEC, 7.0, PAIRS, TABLE_EIGEN)
    system = CoupledSystem(SEC, Transducer("plunge", 0.5, 3.0), flow16, 7.0)
    lam, phi, psi = cont.continued_eigenpairs(ref, system, pairs=None, pole=True)
    assert lam.size == len(ref.lam) + 1 >= 3
    # the transducer pole, continued from -1/(U* r) = -0.0476, moved by the coupling, still real and
    # the mode of largest electrical participation (the reduced model's rule for it, at least 0.1)
    part = np.abs(psi.conj() * phi)
    electrical = part[system.iv] / part.sum(axis=0)
    assert abs(lam[-1].imag) <= 1e-12 and lam[-1].real != pytest.approx(-1 / 21.0, rel=0.01)
    assert electrical[-1] == electrical.max() > 0.1
    J = system.jacobian(system.equilibrium()).toarray()
    dense = np.linalg.eigvals(J)
    for k, z in enumerate(lam):
        assert np.min(np.abs(dense - z)) <= 1e-9, z
        x, p = phi[:, k], psi[:, k]
        assert np.linalg.norm(J @ x - z * x) <= 1e-9 * np.linalg.norm(x)
        assert np.linalg.norm(J.T @ p.conj() - z * p.conj()) <= 1e-9 * np.linalg.norm(p)
    moved = [abs(z - z0) for z, z0 in zip(lam[:-1], ref.lam)]
    assert max(moved) > 1e-3  # the transducer moved them: the continuation did work


def test_a_cell_does_not_depend_on_the_cells_before_it(flow16):
    """The reference depends on the flow, the section and U* only and a cell's own centres are not
    kept: a cell (pitch, chi 0.5, r 1: one centre of its own on 16x6) after other cells, whose paths
    made centres of their own, gives the same bits as the cell alone."""
    b = CoupledSystem(SEC, Transducer("pitch", 0.5, 1.0), flow16, 7.0)
    alone = cont.Reference(flow16, SEC, 7.0, lambda e, s: e.default_shifts(s)[:2], TABLE_EIGEN)
    after = cont.Reference(flow16, SEC, 7.0, lambda e, s: e.default_shifts(s)[:2], TABLE_EIGEN)
    first = cont.continued_eigenpairs(after, b)
    for mount, chi, r in (("plunge", 1.0, 1.0), ("pitch", 1.0, 0.562), ("pitch", 0.25, 1.2), ("flap", 0.5, 1.0)):
        try:
            cont.continued_eigenpairs(after, CoupledSystem(SEC, Transducer(mount, chi, r), flow16, 7.0))
        except cont.ContinuationError:
            pass
    one = cont.continued_eigenpairs(alone, b)
    assert alone.cell_centres == 1 and after.cell_centres > 2
    for got in (first, cont.continued_eigenpairs(after, b)):
        for x, y in zip(one, got):
            assert np.array_equal(x, y)


def test_the_reduced_model_on_continued_modes_is_the_arnoldi_one(flow32):
    """plunge, chi 0.2, r 1 on 32x10: the same retained eigenvalues, operators and cycle."""
    tr = Transducer("plunge", 0.2, 1.0)
    system_at = lambda u: CoupledSystem(SEC, tr, flow32, u)  # noqa: E731
    fast = build_rom(system_at, 7.0)
    arnoldi = build_rom(system_at, 7.0, eigensolver=FlowEigen(flow32, **TABLE_EIGEN).eigensolver(freedoms=PAIRS))
    assert fast.build["eigen_method"] == "continuation"
    la = np.array([m.eigenvalue for _, m in fast.basis.modes])
    lb = np.array([m.eigenvalue for _, m in arnoldi.basis.modes])
    assert np.abs(la - lb).max() <= 1e-10
    assert np.abs(fast.L - arnoldi.L).max() <= 1e-8 * np.abs(arnoldi.L).max()
    a = fast.march(t_end=3000.0, dt=0.2, scheme="bdf2").q[-5000:, 1]
    b = arnoldi.march(t_end=3000.0, dt=0.2, scheme="bdf2").q[-5000:, 1]
    assert np.abs(a).max() == pytest.approx(np.abs(b).max(), rel=1e-5)


@pytest.fixture(scope="module")
def wake32():
    return EulerFlow(SEC, mach=0.10, mesh="32x10", far_field="wake")


def test_the_step_control_keeps_each_mode_on_its_own_path(wake32, monkeypatch):
    """pitch, chi 1, r 5.62 on 32x10 with the wake far field, whose loop modes crowd the pairs: each
    of the 11 reference modes continues to an eigenvalue of its own, the four least damped those of
    the Arnoldi path (to 1e-12); with every step taken whatever Newton lands on (no prediction
    test), two paths end on the same eigenvalue."""
    flow = wake32
    ref = cont.reference(flow, SEC, 7.0, PAIRS, TABLE_EIGEN)
    system = CoupledSystem(SEC, Transducer("pitch", 1.0, 10 ** 0.75), flow, 7.0)
    lam, _, _ = cont.continued_eigenpairs(ref, system, pairs=None)
    assert lam.size == len(ref.lam) == 11
    arnoldi = FlowEigen(flow, **TABLE_EIGEN).eigensolver(freedoms=PAIRS)(system)[0]
    for z in sorted(lam, key=lambda z: -z.real)[:4]:
        assert np.min(np.abs(arnoldi - z)) <= 1e-12
    monkeypatch.setattr(cont, "PREDICTED", np.inf)
    with pytest.raises(cont.ContinuationError, match="two modes met"):
        cont.continued_eigenpairs(ref, system, pairs=None)


def test_the_forced_pair_on_the_centres_is_the_factorised_one(wake32):
    """The forced pair's two solves at i omega_F on the continuation's centres (StructuralSolves)
    equal the bordered solves on a factorisation of R_w - i omega_F I (ShiftInvert) to 1e-10; a
    right-hand side with flow entries is refused; the reduced model (32x10, wake, plunge chi 0.2,
    r 1, the forced basis) built on them has the factorised one's basis and operator to 1e-10 and
    its cycle to 1e-5."""
    from euler_flow.shift_invert import ShiftedFlow, ShiftInvert

    tr = Transducer("plunge", 0.2, 1.0)
    at = lambda u: CoupledSystem(SEC, tr, wake32, u)  # noqa: E731
    solve = wake32.eigen_analysis().eigensolver(freedoms=PAIRS, pairs=1)
    rom = build_rom(at, 7.0, eigensolver=solve)
    assert rom.build["basis"] == "forced" and solve.method == "continuation"
    system = at(7.0)
    sigma = rom.basis.forced_shift
    fast = solve.structural_shifted(system, sigma)
    assert isinstance(fast, cont.StructuralSolves)
    plain = ShiftInvert(system, ShiftedFlow(wake32, sigma))
    e_alpha = np.zeros(system.n)
    e_alpha[1] = 1.0
    pairs = ((fast.solve(system.b_nl), plain.solve(system.b_nl)), (fast.solve_h(e_alpha), plain.solve_h(e_alpha)))
    for got, ref in pairs:
        assert np.linalg.norm(got - ref) <= 1e-10 * np.linalg.norm(ref)
    with pytest.raises(ValueError, match="vanish in the flow's states"):
        fast.solve(np.ones(system.n))
    factorised = build_rom(at, 7.0, eigensolver=lambda s: solve(s))  # the same modes, no structural_shifted
    for a, b in ((rom.basis.V, factorised.basis.V), (rom.basis.W, factorised.basis.W), (rom.L, factorised.L)):
        assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max()
    a = rom.march(t_end=3000.0, dt=0.2, scheme="bdf2").q[-5000:, 1]
    b = factorised.march(t_end=3000.0, dt=0.2, scheme="bdf2").q[-5000:, 1]
    assert np.abs(a).max() == pytest.approx(np.abs(b).max(), rel=1e-5)


def test_a_mode_out_of_reach_falls_back_to_the_arnoldi_path(flow32, monkeypatch):
    """pitch, chi 1, r 5.62 on 32x10 moves its modes beyond the reference's centres, and its paths
    make two centres of their own: with a budget of one the eigensolver says so and gives the
    Arnoldi basis."""
    system = CoupledSystem(SEC, Transducer("pitch", 1.0, 10 ** 0.75), flow32, 7.0)
    solve = flow32.eigen_analysis().eigensolver(freedoms=PAIRS)
    ref = cont.reference(flow32, SEC, 7.0, PAIRS, TABLE_EIGEN)
    made = ref.cell_centres
    solve(system)
    assert solve.method == "continuation" and ref.cell_centres == made + 2
    monkeypatch.setattr(cont, "CELL_CENTRES", 1)
    lam, _, _ = solve(system)
    assert solve.method.startswith("arnoldi (continuation: ") and "more than the cell's 1 centres" in solve.method
    expect = FlowEigen(flow32, **TABLE_EIGEN).eigensolver(freedoms=PAIRS)(system)[0]
    assert np.array_equal(lam, expect)


def test_a_basis_of_more_pairs_than_the_search_found_widens_it(flow16):
    """16x6 at U* 8: the 10 eigenvalues about each of the plunge and pitch frequencies hold fewer
    than 4 eligible pairs, so pairs:4 searches again with 20 and finds its fourth (on 96x32: 3 with
    10, 4 with 20); pairs:6 cannot be had and says how many the wider search found."""
    from harvester_rom.selection import FewPairsError

    at = lambda u: CoupledSystem(SEC, Transducer("plunge", 0.2, 1.0), flow16, u)  # noqa: E731
    rom = build_rom(at, 8.0, basis="pairs:4")
    assert rom.build["eigen_method"] == "arnoldi (k = 20)" and rom.m == 8
    with pytest.raises(FewPairsError, match="needs 6 eligible pairs; the spectrum has 4"):
        build_rom(at, 8.0, basis="pairs:6")
    assert build_rom(at, 7.0, basis="pairs:4").build["eigen_method"] == "continuation"
