"""Rung 1, operator level: the strip-theory matrices, the Jacobian and the contract."""
import math

import numpy as np
import pytest

from aero_struct import CoupledSystem, InputError, SectionParams, StripTheory, Transducer
from aero_struct.section import normalisation
from aero_struct.strip import WAGNER_EPS, WAGNER_PSI
from aero_struct.theodorsen import theodorsen_functions

SEC = SectionParams()


def test_theodorsen_functions_at_paper_hinge():
    # docs/strip_theory.md, Theodorsen's flap functions: values printed to 6 decimals.
    T = theodorsen_functions(0.5, -0.5)
    expected = dict(T1=-0.125920, T3=-0.053203, T4=-0.614185, T5=-0.939723, T7=0.013250, T8=0.090586,
                    T9=0.261799, T10=1.913223, T11=1.299038, T12=0.070668, T13=0.056335)
    for name, value in expected.items():
        assert getattr(T, name) == pytest.approx(value, abs=5e-7), name


def test_assembled_matrices_match_the_reference_values():
    # docs/strip_theory.md, the fold into M, C, K: printed to 6 decimals (W to 4-5 significant digits).
    s = CoupledSystem(SEC, Transducer(), StripTheory(SEC), 7.0)
    k = np.diag([(0.2 / 7.0) ** 2, 1.0 / 49.0, (3.5 / 7.0) ** 2])
    np.testing.assert_allclose(s.dyn.M, [[1.01, 0.255, 0.012901], [1.02, 1.015, 0.076462],
                                     [2.061884, 3.055143, 1.008615]], atol=5e-7)
    np.testing.assert_allclose(s.dyn.C, [[0.01, 0.02, 0.004022], [0, 0.04, 0.013333],
                                     [0.017976, 0.128122, 0.068317]], atol=5e-7)
    np.testing.assert_allclose(s.dyn.K - k, [[0.00216, 0.01216, 0.006537], [0, 0, 0.01654],
                                         [0.003883, 0.021859, 0.049862]], atol=5e-7)
    W = StripTheory(SEC)._W
    np.testing.assert_allclose(W[:, 0:6:2], [[6.8318e-6, -1.4332e-4, -9.0029e-5], [0, 0, 0],
                                             [1.2281e-5, -2.5763e-4, -1.6184e-4]], rtol=5e-5, atol=1e-12)
    np.testing.assert_allclose(W[:, 1:6:2], [[6.03e-4, -1.407e-3, -1.099e-3], [0, 0, 0],
                                             [1.084e-3, -2.529e-3, -1.976e-3]], rtol=5e-4, atol=1e-12)


def _state(seed=1):
    rng = np.random.default_rng(seed)
    x = 0.05 * rng.standard_normal(15)
    x[1] = 0.08
    return x


@pytest.mark.parametrize("mount", ["none", "plunge", "pitch", "flap"])
def test_jacobian_matches_central_differences(mount):
    s = CoupledSystem(SEC, Transducer(mount, 0.3, 2.0), StripTheory(SEC), 6.5)
    x = _state()
    J = s.jacobian(x)
    h = 1e-6
    Jfd = np.column_stack([(s.F(x + h * e) - s.F(x - h * e)) / (2 * h) for e in np.eye(15)])
    # central differences of a cubic: truncation beta h^2/U*^2 ~ 2e-12, round-off ~1e-10
    np.testing.assert_allclose(J, Jfd, atol=1e-9, rtol=0)


def test_jacobian_is_complex_step_exact():
    s = CoupledSystem(SEC, Transducer("pitch", 0.5, 10.0), StripTheory(SEC), 6.5)
    x = _state(2)
    J = s.jacobian(x)
    h = 1e-30
    Jcs = np.column_stack([(s.F_blocks(x + 1j * h * e)).imag / h for e in np.eye(15)])
    np.testing.assert_allclose(J, Jcs, atol=1e-15, rtol=1e-13)


def test_fast_path_equals_contract_assembly():
    s = CoupledSystem(SEC, Transducer("flap", 0.2, 1.0), StripTheory(SEC), 7.0)
    x = _state(3)
    np.testing.assert_allclose(s.F(x), s.F_blocks(x), rtol=1e-13, atol=1e-16)


def test_the_polynomial_form_is_the_right_hand_side_and_a_gust_has_none():
    """G [x; z^2; z^3], z = Q x (what harvester_rom.compiled marches) is F; with a gust F depends
    on tau and there is no such form."""
    from aero_struct.gust import parse_gust

    s = CoupledSystem(SEC, Transducer("pitch", 0.5, 3.0), StripTheory(SEC), 6.8)
    G, Q = s.polynomial()
    for seed in (1, 2):
        x = _state(seed)
        z = Q @ x
        np.testing.assert_allclose(G @ np.concatenate((x, z**2, z**3)), s.F(x), rtol=1e-13, atol=1e-16)
    gust = parse_gust("1-cos:amp=0.01,length=20")
    gusty = CoupledSystem(SEC, Transducer("pitch", 0.5, 3.0), StripTheory(SEC, gust=gust), 6.8)
    assert gusty.polynomial() is None


def test_initial_state_reproduces_lee_initial_condition_forcing():
    # Lee's f_IC = -sum_k e^{-eps_k tau} D s psi_k eps_k R (rq1 . q0): the Wagner loads of the homogeneous
    # solution w0^(k) e^{-eps_k tau} must equal it for every tau, i.e. coefficient by coefficient.
    aero = StripTheory(SEC)
    s = 1.0 / (math.pi * SEC.mu)
    D = normalisation(SEC)
    q0 = np.array([0.03, -0.02, 0.05])
    w0 = aero.initial_state(q0)
    for k in range(2):
        wk = np.zeros(8)
        wk[k:6:2] = w0[k:6:2]
        f_ic = -D @ aero.R * s * WAGNER_PSI[k] * WAGNER_EPS[k] * (aero.rq1 @ q0)
        np.testing.assert_allclose(aero.loads(wk, q0, 0 * q0), f_ic, rtol=1e-13, atol=1e-18)
    assert np.all(w0[6:] == 0.0)


def test_voltage_row_is_the_circuit_equation():
    # v' = q_j' - v/(U* r): the row is exact and linear, so J equals it to the last bit.
    for mount, j in (("plunge", 0), ("pitch", 1), ("flap", 2)):
        s = CoupledSystem(SEC, Transducer(mount, 0.2, 3.0), StripTheory(SEC), 7.0)
        row = np.zeros(15)
        row[3 + j] = 1.0
        row[s.iv] = -1.0 / (7.0 * 3.0)
        np.testing.assert_array_equal(s.jacobian(_state())[s.iv], row)
        # and the back-coupling column is -M^-1 kappa e_j with kappa = chi k_j
        k_j = [(0.2 / 7) ** 2, 1 / 49, (3.5 / 7) ** 2][j]
        np.testing.assert_allclose(s.A[3:6, s.iv], -s.dyn.Minv[:, j] * 0.2 * k_j, rtol=1e-15)


def test_power_is_chi_v_squared_over_r():
    tr = Transducer("plunge", 0.37, 2.5)
    v = np.linspace(-0.2, 0.2, 9)
    np.testing.assert_allclose(tr.power(v), 0.37 * v**2 / 2.5, rtol=1e-15)
    assert tr.common_factor(SEC) == pytest.approx(0.04)
    assert Transducer("pitch", 0.2, 1).common_factor(SEC) == pytest.approx(0.25)
    assert Transducer("flap", 0.2, 1).common_factor(SEC) == pytest.approx(0.0791**2 * 3.5**2)


@pytest.mark.parametrize("values, word", [
    ({"mu": 0.0}, "mu"), ({"mu": -5.0}, "mu"), ({"r_alpha": 0.0}, "r_alpha"), ({"omega": -0.2}, "omega"),
    ({"x_alpha": 0.6}, "positive definite"), ({"zeta_xi": -0.1}, "zeta_xi"), ({"c": 1.2}, "c"),
    ({"mu": float("nan")}, "finite"),
])
def test_nonphysical_section_parameters_are_rejected(values, word):
    with pytest.raises(InputError, match=word):
        SectionParams().with_values(**values)


@pytest.mark.parametrize("kwargs, word", [
    (dict(mount="tail"), "mounting"), (dict(mount="plunge", r=0.0), "r must"), (dict(mount="plunge", r=-1.0), "r must"),
    (dict(mount="pitch", chi=-0.1), "chi"), (dict(mount="pitch", chi=float("inf")), "finite"),
])
def test_bad_transducer_values_are_rejected(kwargs, word):
    with pytest.raises(InputError, match=word):
        Transducer(**kwargs)


class _SparseStrip(StripTheory):
    """Strip theory presenting sparse blocks, as a flow solver does."""

    linear = False

    def jacobian_blocks(self, w=None, q=None, qd=None):
        import scipy.sparse as sp

        b = super().jacobian_blocks(w, q, qd)
        return {k: (sp.csr_matrix(v) if k in ("R_w", "R_q", "f_w") else v) for k, v in b.items()}


def test_sparse_assembly_equals_dense():
    tr = Transducer("pitch", 0.3, 2.0)
    dense = CoupledSystem(SEC, tr, StripTheory(SEC), 6.8)
    sparse = CoupledSystem(SEC, tr, _SparseStrip(SEC), 6.8)
    x = _state(4)
    J = sparse.jacobian(x)
    assert J.format == "csc"
    np.testing.assert_allclose(J.toarray(), dense.jacobian(x), rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(sparse.F(x), dense.F(x), rtol=1e-13, atol=1e-16)
