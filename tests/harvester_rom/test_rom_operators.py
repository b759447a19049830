"""Rung 6 (ROM), the reduced operators on strip theory: L at the construction velocity carries the
retained eigenvalues, B_r vanishes, C_r by differences equals the exact cubic of
F = A x + b alpha^3, all from residual evaluations only."""
from math import comb

import numpy as np
import pytest

from aero_struct import InputError, SectionParams, Transducer
from analysis.runs import system_factory
from harvester_rom import DifferenceParams, build_rom

AT = system_factory("strip", SectionParams(), Transducer("plunge", 0.2, 1.0))


@pytest.fixture(scope="module")
def rom7():
    return build_rom(AT, 7.0, "paper", 7.0)


def exact_cubic(rom):
    """C_r of F = A x + b alpha^3: C(u, v, w) = 6 b u_alpha v_alpha w_alpha, projected."""
    s, V, W = rom.system, rom.basis.V, rom.basis.W
    e = np.zeros(s.n)
    e[1] = 1.0
    b = s.F(e) - s.A @ e
    return 6.0 * np.einsum("i,j,k,l->ijkl", W @ b, V[1], V[1], V[1])


def test_reduced_linear_operator_at_construction_velocity_is_the_retained_spectrum(rom7):
    lam = np.array([m.eigenvalue for _, m in rom7.basis.modes])
    expected = np.sort_complex(np.r_[lam, lam.conj()])
    assert np.abs(np.sort_complex(rom7.eigenvalues()) - expected).max() < 1e-13
    # real block form of Lambda: [[Re, -Im], [Im, Re]] per pair, zero elsewhere
    block = np.zeros((4, 4))
    for k, z in enumerate(lam):
        block[2 * k:2 * k + 2, 2 * k:2 * k + 2] = [[z.real, -z.imag], [z.imag, z.real]]
    assert np.abs(rom7.L - block).max() < 1e-13


def test_off_the_construction_velocity_L_is_formed_at_the_march_velocity():
    rom = build_rom(AT, 8.0, "paper", 7.0)
    assert rom.basis.ustar == 7.0 and rom.ustar == 8.0
    off = rom.L.copy()
    off[0:2, 0:2] = off[2:4, 2:4] = 0.0
    assert np.abs(off).max() > 1e-3  # no longer block-diagonal
    # the flutter eigenvalue of the fixed basis is close to the true one at 8.0 (both unstable)
    true = build_rom(AT, 8.0, "paper").eigenvalues()
    assert np.abs(np.sort_complex(rom.eigenvalues())[-1] - np.sort_complex(true)[-1]) < 5e-3
    assert rom.eigenvalues().real.max() > 0.03


def test_quadratic_tensor_vanishes_for_the_symmetric_section(rom7):
    # F = A x + b alpha^3 is odd: the central second difference cancels to round-off
    assert rom7.b_over_c < 1e-10
    assert rom7.summary()["max_abs_C_r"] > 0.1


@pytest.mark.parametrize("h", [1e-5, 1e-2, 1e-1])
def test_cubic_by_differences_equals_the_exact_cubic(h):
    rom = build_rom(AT, 7.5, "paper", 7.0, differences=DifferenceParams(h2=h, h3=h))
    Cx = exact_cubic(rom)
    # the third difference is exact for a cubic; what is left is round-off eps |F| / h^3
    tol = {1e-5: 1e-4, 1e-2: 1e-9, 1e-1: 1e-11}[h]
    assert np.abs(rom.C_r - Cx).max() <= tol * np.abs(Cx).max()
    # fully symmetric
    assert np.allclose(rom.C_r, rom.C_r.transpose(0, 2, 1, 3)) and np.allclose(rom.C_r, rom.C_r.transpose(0, 1, 3, 2))


def test_tensors_are_matrix_free(rom7):
    """Only residual evaluations: F(0), 2 per second difference, 4 per third difference."""
    m = rom7.m
    expected = 1 + 2 * (m + 2 * comb(m, 2)) + 4 * (m + 2 * comb(m, 2) + 4 * comb(m, 3))
    assert rom7.summary()["residual_evaluations"] == expected == 161


def test_reduced_jacobian_is_the_derivative_of_the_reduced_rhs():
    rom = build_rom(AT, 7.5, "+all", 7.0)
    y = np.random.default_rng(0).standard_normal(rom.m) * 0.05
    h = 1e-6
    fd = np.column_stack([(rom.rhs(y + h * e) - rom.rhs(y - h * e)) / (2 * h) for e in np.eye(rom.m)])
    assert np.abs(rom.jacobian(y) - fd).max() < 1e-7 * np.abs(fd).max()
    # and the rhs is the expansion L y + B_r(y,y)/2 + C_r(y,y,y)/6
    ref = rom.L @ y + 0.5 * np.einsum("ijk,j,k->i", rom.B_r, y, y) + np.einsum("ijkl,j,k,l->i", rom.C_r, y, y, y) / 6
    assert np.allclose(rom.rhs(y), ref, atol=1e-15)


@pytest.mark.parametrize("m", [1, 2, 4, 5])
def test_power_sums_represent_any_symmetric_quadratic_and_cubic(m):
    """The reduced rhs evaluates B_r and C_r as sums of powers of linear forms: exact for any
    symmetric tensors (to round-off), so a flow model's nonzero B_r is carried too."""
    from itertools import permutations

    from harvester_rom.tensors import power_sums

    rng = np.random.default_rng(m)
    B = rng.standard_normal((m, m, m))
    B = (B + B.transpose(0, 2, 1)) / 2
    C = rng.standard_normal((m, m, m, m))
    C = sum(C.transpose((0,) + tuple(1 + np.array(p))) for p in permutations(range(3))) / 6
    Q, P2, P3 = power_sums(B, C)
    for y in rng.standard_normal((5, m)):
        z = Q @ y
        assert np.allclose(P2 @ z ** 2, 0.5 * np.einsum("ijk,j,k->i", B, y, y), atol=1e-12)
        assert np.allclose(P3 @ z ** 3, np.einsum("ijkl,j,k,l->i", C, y, y, y) / 6, atol=1e-12)


def test_spring_cubic_is_all_of_the_strip_cubic(rom7):
    """cubic='spring' keeps the spring's part 6 W b_nl (V_alpha)^3 alone and no residual is
    differenced; on strip theory, whose only nonlinearity is the spring, that is the whole C_r."""
    spring = build_rom(AT, 7.0, "paper", 7.0, cubic="spring")
    Cx = exact_cubic(rom7)
    assert np.abs(spring.C_r - Cx).max() <= 1e-13 * np.abs(Cx).max()
    assert not spring.B_r.any() and spring.summary()["residual_evaluations"] == 0
    assert np.abs(rom7.C_r - spring.C_r).max() <= 1e-9 * np.abs(Cx).max()


def test_unknown_cubic_is_refused():
    with pytest.raises(InputError, match="unknown cubic"):
        build_rom(AT, 7.0, "paper", 7.0, cubic="quartic")
