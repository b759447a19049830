"""Rung 6 (ROM), the basis: biorthonormal eigenvectors and mode selection by rule on strip
theory, plunge mounting, chi 0.2, r 1.0, U* = 7.0 (the modes of docs/rom_method.md, section 2)."""
import numpy as np
import pytest

from aero_struct import InputError, SectionParams, Transducer
from aero_struct.stability import dense_eigensolver
from analysis.runs import system_factory
from harvester_rom import ModeSelectionError, build_rom, classify, eigenpairs, make_basis, select

AT = system_factory("strip", SectionParams(), Transducer("plunge", 0.2, 1.0))
# docs/rom_method.md, section 2 (printed to 6 decimals)
FLUTTER, SECOND = 0.020091 + 0.073765j, -0.071964 + 0.056356j
FLAP, LAG, ELECTRICAL = -0.012341 + 0.577598j, -0.025286, -0.138458


@pytest.fixture(scope="module")
def system():
    return AT(7.0)


@pytest.fixture(scope="module")
def eig(system):
    return eigenpairs(system)


def test_left_and_right_eigenvectors_are_biorthonormal(system, eig):
    # 15 states, one representative per pair plus the real modes: 3 pairs and 9 real modes
    assert eig.n_modes == 12 and eig.is_real.sum() == 9
    assert np.allclose(np.linalg.norm(eig.phi, axis=0), 1.0, atol=1e-14)
    # round-off of a dense 15 x 15 solve (measured 7.2e-15 over all 15 modes)
    assert eig.biorthonormality_error() < 1e-12
    A = system.A
    lam, phi, psi = eig.complete()
    assert np.abs(A @ phi - phi * lam).max() < 1e-12
    assert np.abs(psi.conj().T @ A - lam[:, None] * psi.conj().T).max() < 1e-10


def test_the_paper_basis_is_picked_by_share_and_frequency(system, eig):
    modes = classify(eig, system)
    retained = select(modes, "paper")
    assert [r for r, _ in retained] == ["flutter", "second"]
    lam = [m.eigenvalue for _, m in retained]
    assert lam[0] == pytest.approx(FLUTTER, abs=1e-6) and lam[1] == pytest.approx(SECOND, abs=1e-6)
    flutter = retained[0][1]
    assert flutter.structural_fraction == pytest.approx(0.454, abs=5e-4)
    assert flutter.shares == pytest.approx((0.901, 0.099, 0.001), abs=5e-4)
    assert retained[1][1].structural_fraction == pytest.approx(0.249, abs=5e-4)
    # the flap pair, less damped than the second pair, is excluded as flap-dominated (share 0.997) ...
    flap = next(m for m in modes if abs(m.eigenvalue - FLAP) < 1e-5)
    assert flap.dominant == "flap" and flap.shares[2] == pytest.approx(0.997, abs=5e-4)
    # ... and the real plunge lag mode by frequency, although it is structural (0.137)
    lag = next(m for m in modes if abs(m.eigenvalue - LAG) < 1e-5)
    assert lag.type == "real" and lag.structural_fraction == pytest.approx(0.137, abs=5e-4)
    # the spurious Wagner modes carry no structure
    wagner = [m for m in modes if min(abs(m.eigenvalue + 0.0455), abs(m.eigenvalue + 0.3)) < 1e-9]
    assert len(wagner) == 4 and max(m.structural_fraction for m in wagner) < 1e-12


def test_named_bases(system, eig):
    modes = classify(eig, system)
    lam = lambda name: [m.eigenvalue for _, m in select(modes, name)]  # noqa: E731
    assert lam("+flap")[2] == pytest.approx(FLAP, abs=1e-6)
    assert lam("+electrical")[2] == pytest.approx(ELECTRICAL, abs=1e-6)  # the transducer pole
    assert lam("+lag")[2] == pytest.approx(LAG, abs=1e-6)
    assert sorted(r for r, _ in select(modes, "+all")) == ["electrical", "flap", "flutter", "lag", "second"]
    assert lam("pairs:2") == lam("paper") and lam("pairs:1") == lam("paper")[:1]
    # strip theory has only two eligible pairs
    with pytest.raises(ModeSelectionError):
        select(modes, "pairs:3")
    for bad in ("papers", "pairs:0", "pairs:x", "+wagner"):
        with pytest.raises(InputError):
            select(modes, bad)


def test_real_form_and_real_modes_enter_once(system, eig):
    b = make_basis(system, eig, select(classify(eig, system), "+all"))
    assert b.m == 2 * 3 + 2  # three pairs and two real modes
    assert b.real_form_error() < 1e-13 and b.biorthonormality_error() < 1e-12
    # x = V y is 2 Re(Phi z) with z = Psi^H x for pairs, and phi_r psi_r^H x for a real mode
    x = np.random.default_rng(1).standard_normal(system.n)
    lam, phi, psi = eig.complete([m.index for _, m in b.modes])
    z = psi.conj().T @ x
    assert np.allclose(b.states(b.coordinates(x)), (phi @ z).real, atol=1e-13)


def test_the_eigensolver_plugs_in_and_selection_ignores_order(system):
    """A solver that returns modes near shifts only, in its own order, with the Im < 0 member
    of a pair and its own scaling, gives the same reduced model: selection is by rule."""

    def shuffled(s):
        lam, phi, psi = dense_eigensolver(s)
        keep = np.flatnonzero(lam.imag <= 0.0)[::-1]  # Im < 0 members of the pairs, reversed
        scale = np.linspace(2.0, 5.0, keep.size) * np.exp(1j * np.arange(keep.size))
        return lam[keep], phi[:, keep] * scale, psi[:, keep] / 3.0

    a = build_rom(AT, 7.5, "paper", 7.0)
    b = build_rom(AT, 7.5, "paper", 7.0, eigensolver=shuffled)
    assert [m.eigenvalue for _, m in a.basis.modes] == pytest.approx([m.eigenvalue for _, m in b.basis.modes])
    # the real form is invariant under eigenvector scaling: V W and L agree to round-off
    assert np.allclose(a.basis.V @ a.basis.W, b.basis.V @ b.basis.W, atol=1e-12)
    assert np.allclose(np.sort_complex(a.eigenvalues()), np.sort_complex(b.eigenvalues()), atol=1e-13)
