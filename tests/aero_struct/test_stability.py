"""Rung 1: the strip-theory flutter boundary, the spectrum and the transducer's effect on it."""
import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer
from aero_struct.section import normalisation
from aero_struct.stability import flutter_boundary, leading_oscillatory, modes
from aero_struct.strip import WAGNER_EPS, WAGNER_PSI

SEC = SectionParams()
AERO = StripTheory(SEC)


def boundary(transducer=Transducer(), section=SEC, **kw):
    aero = AERO if section is SEC else StripTheory(section)
    return flutter_boundary(lambda u: CoupledSystem(section, transducer, aero, u), **kw)


def spectrum(transducer, ustar, section=SEC):
    return np.linalg.eigvals(CoupledSystem(section, transducer, StripTheory(section), ustar).A)


def test_baseline_flutter_boundary():
    res = boundary()
    # the paper's 6.3246 and 0.0846, to the 8 digits of the reference implementation (docs/strip_theory.md)
    assert res.ustar_f == pytest.approx(6.32459194, abs=1e-8)
    assert res.omega_f == pytest.approx(0.08455209, abs=1e-8)
    # the critical eigenvalue sits on the imaginary axis to the Illinois tolerance
    assert abs(res.eigenvalue.real) < 1e-12


def _assert_contains(eigs, expected, tol):
    for z in expected:
        assert np.min(np.abs(eigs - z)) < tol, z


def test_spectrum_at_the_baseline_boundary():
    eigs = spectrum(Transducer(), 6.32459194)
    _assert_contains(eigs, [0.084552j, -0.012903 + 0.638375j, -0.045693 + 0.076605j, -0.03144, -0.2721,
                            -0.0455, -0.3, -0.13, -1.0], 6e-6)
    # the six per-freedom Wagner states give -eps_1 and -eps_2 twice each, unobservable in the loads
    assert np.sum(np.abs(eigs + 0.0455) < 1e-9) == 2
    assert np.sum(np.abs(eigs + 0.3) < 1e-9) == 2


def test_spectrum_at_the_construction_point():
    eigs = spectrum(Transducer("plunge", 0.2, 1.0), 7.0)
    _assert_contains(eigs, [0.020091 + 0.073765j, -0.012341 + 0.577598j, -0.071964 + 0.056356j,
                            -0.138458, -0.025286], 6e-7)


def test_mode_table_at_the_construction_point():
    ms = modes(CoupledSystem(SEC, Transducer("plunge", 0.2, 1.0), AERO, 7.0))
    flutter, flap = ms[0], ms[1]
    assert flutter.type == "pair" and flutter.kind == "structural" and flutter.eigenvalue.real > 0
    assert flutter.shares[0] == pytest.approx(0.90, abs=0.01) and flutter.shares[1] == pytest.approx(0.10, abs=0.01)
    assert flap.shares[2] > 0.99 and flap.kind == "structural"
    pole = min(ms, key=lambda m: abs(m.eigenvalue + 0.138458))
    assert pole.type == "real" and pole.kind == "electrical"
    for m in ms:  # participation factors are fractions of one
        assert sum(m.participation.values()) == pytest.approx(1.0, abs=1e-12)
    wagner = [m for m in ms if abs(m.eigenvalue + 0.0455) < 1e-9]
    assert len(wagner) == 2 and all(m.participation["structural"] < 1e-12 for m in wagner)


@pytest.mark.parametrize("mount", ["plunge", "pitch", "flap"])
def test_zero_coupling_leaves_the_spectrum_and_adds_the_circuit_pole(mount):
    ustar, r = 7.0, 1.0
    base = spectrum(Transducer(), ustar)
    with_pole = spectrum(Transducer(mount, 0.0, r), ustar)
    assert abs(leading_oscillatory(with_pole) - leading_oscillatory(base)) < 1e-12
    k = np.argmin(np.abs(with_pole + 1.0 / (ustar * r)))
    assert abs(with_pole[k] + 1.0 / (ustar * r)) < 1e-12
    rest = np.sort_complex(np.delete(with_pole, k))
    base = np.sort_complex(np.delete(base, np.argmin(np.abs(base + 1.0) + np.abs(base.imag))))  # the dummy pole
    np.testing.assert_allclose(rest, base, atol=1e-10)


def test_shift_direction_for_each_mounting():
    base = boundary().ustar_f
    shift = {m: boundary(Transducer(m, 0.5, 10.0)).ustar_f - base for m in ("plunge", "pitch", "flap")}
    assert shift["plunge"] < 0.0  # destabilising
    assert shift["pitch"] > 0.0  # stabilising, by tens of percent
    assert shift["pitch"] / base > 0.1
    assert shift["flap"] < 0.0  # destabilising and an order of magnitude weaker than plunge
    assert abs(shift["flap"]) < 0.1 * abs(shift["plunge"])


@pytest.mark.parametrize("mount", ["plunge", "pitch", "flap"])
def test_short_circuit_recovers_the_baseline(mount):
    base = boundary().ustar_f
    # kappa v ~ chi k_j U* r q_j': the shift vanishes linearly with r
    assert abs(boundary(Transducer(mount, 0.5, 1e-6)).ustar_f - base) < 1e-5


@pytest.mark.parametrize("mount, name, factor", [("plunge", "omega", 0.2), ("flap", "omega_delta", 3.5)])
def test_open_circuit_is_an_added_stiffness(mount, name, factor):
    chi = 0.5
    stiffer = SEC.with_values(**{name: factor * np.sqrt(1.0 + chi)})
    # v -> q_j multiplies that freedom's stiffness by (1 + chi); the residual is O(1/r)
    assert abs(boundary(Transducer(mount, chi, 1e7)).ustar_f - boundary(section=stiffer).ustar_f) < 1e-6


def test_open_circuit_pitch_is_an_added_pitch_stiffness():
    chi, ustar = 0.5, 7.5
    open_circuit = spectrum(Transducer("pitch", chi, 1e9), ustar)
    s = CoupledSystem(SEC, Transducer(), AERO, ustar)
    A = s.A.copy()
    A[3:6, 1] -= s.dyn.Minv[:, 1] * chi / ustar**2  # K_alpha,alpha -> (1 + chi) / U*^2
    assert abs(leading_oscillatory(open_circuit) - leading_oscillatory(np.linalg.eigvals(A))) < 1e-7


def test_flap_locked_limit_is_the_two_dof_boundary():
    # omega_delta -> infinity locks the flap: the 2-DOF Lee, Price & Wong (1999) section, U*_F = 6.2851
    res = boundary(section=SEC.with_values(omega_delta=1000.0))
    assert round(res.ustar_f, 4) == 6.2851 and round(res.omega_f, 4) == 0.0840


def _eight_state_matrix(section, transducer, ustar):
    """An independent assembly with two lag states on the downwash Q, I_k' = Q - eps_k I_k (no per-freedom
    Wagner states): its spectrum must be the 15-state one less the four unobservable -eps_k."""
    aero = StripTheory(section)
    s15 = CoupledSystem(section, transducer, aero, ustar)
    s = 1.0 / (np.pi * section.mu)
    DR = normalisation(section) @ aero.R * s
    sigma = sum(p * e for p, e in zip(WAGNER_PSI, WAGNER_EPS))
    K8 = s15.dyn.K + sigma * np.outer(DR, aero.rq1)  # I_k holds the rq1.q part that the w-form folds into K
    A = np.zeros((9, 9))  # q, q', I_1, I_2, v
    Minv = s15.dyn.Minv
    A[0:3, 3:6] = np.eye(3)
    A[3:6, 0:3] = -Minv @ K8
    A[3:6, 3:6] = -Minv @ s15.dyn.C
    for k in range(2):
        A[3:6, 6 + k] = Minv @ DR * WAGNER_PSI[k] * WAGNER_EPS[k]
        A[6 + k, 0:3] = aero.rq0
        A[6 + k, 3:6] = aero.rq1
        A[6 + k, 6 + k] = -WAGNER_EPS[k]
    if transducer.j is not None:
        A[3:6, 8] = -Minv[:, transducer.j] * transducer.kappa(section, ustar)
        A[8, 3 + transducer.j] = 1.0
    A[8, 8] = -transducer.decay_rate(ustar)
    return A, s15.A


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fifteen_state_spectrum_contains_the_eight_state_model(seed):
    rng = np.random.default_rng(seed)
    section = SEC.with_values(mu=rng.uniform(20, 200), omega=rng.uniform(0.1, 0.9), omega_delta=rng.uniform(1.5, 5),
                              a_h=rng.uniform(-0.7, 0.2), x_alpha=rng.uniform(0.0, 0.3), r_alpha=rng.uniform(0.4, 0.7),
                              c=rng.uniform(0.3, 0.8), zeta_xi=rng.uniform(0, 0.05), zeta_alpha=rng.uniform(0, 0.05))
    tr = Transducer(["plunge", "pitch", "flap"][seed], rng.uniform(0.05, 1.0), rng.uniform(0.1, 10))
    A8, A15 = _eight_state_matrix(section, tr, rng.uniform(4, 9))
    e15 = np.linalg.eigvals(A15)
    for z in np.linalg.eigvals(A8):
        assert np.min(np.abs(e15 - z)) < 1e-10 * max(1.0, abs(z))
