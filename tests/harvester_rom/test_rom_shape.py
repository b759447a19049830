"""The orbit shape (plunge-to-pitch ratio and phase) in the conventions of aero_struct.cycles."""
import numpy as np
import pytest

from aero_struct.cycles import measure_cycle
from harvester_rom import eigenvector_shape, orbit_shape


def test_phase_is_positive_when_xi_leads_and_ratio_is_the_amplitude_ratio():
    t = np.arange(0.0, 1000.0, 0.05)
    w = 0.085
    alpha = 0.05 * np.sin(w * t)
    xi = 0.13 * np.sin(w * t + np.radians(20.0))  # xi reaches each phase 20 degrees earlier
    s = orbit_shape(t, alpha, xi)
    assert s.phase_xi_alpha_deg == pytest.approx(20.0, abs=0.05)  # whole cycles: harmonic leakage-free
    assert s.ratio_xi_alpha == pytest.approx(2.6, rel=1e-5)  # extrema refined by parabolas
    assert s.period == pytest.approx(2 * np.pi / w, rel=1e-6)
    assert orbit_shape(t, alpha, -xi).phase_xi_alpha_deg == pytest.approx(-160.0, abs=0.05)


def test_orbit_shape_equals_measure_cycle_on_a_cycle_with_harmonics():
    t = np.arange(0.0, 3000.0, 0.2)
    w = 0.0846
    env = 1.0 - np.exp(-t / 300.0)
    alpha = env * (0.05 * np.cos(w * t) + 0.002 * np.cos(3 * w * t + 0.3))
    xi = env * (0.13 * np.cos(w * t + 0.17) + 0.01 * np.cos(3 * w * t - 1.0))
    m = measure_cycle(t, alpha, xi, 0 * t, 0 * t, 0 * t, 1000.0, 1.0)
    s = orbit_shape(t, alpha, xi, 1000.0)
    assert s.ratio_xi_alpha == pytest.approx(m.ratio_xi_alpha, rel=1e-12)
    assert s.phase_xi_alpha_deg == pytest.approx(m.phase_xi_alpha_deg, rel=1e-12)
    assert s.period == pytest.approx(m.period, rel=1e-12) and s.cycles == m.cycles


def test_eigenvector_shape_uses_the_same_convention():
    # x = 2 Re(phi z), z = e^{i w t}: xi = 2|phi_xi| cos(w t + arg phi_xi)
    phi = np.array([3.0 * np.exp(0.5j), 1.0, 0.0])
    ratio, phase = eigenvector_shape(phi)
    t = np.arange(0.0, 2000.0, 0.1)
    x = 2.0 * np.real(np.outer(np.exp(0.08j * t), phi))
    s = orbit_shape(t, x[:, 1], x[:, 0])
    assert ratio == pytest.approx(3.0) and phase == pytest.approx(np.degrees(0.5))
    assert s.ratio_xi_alpha == pytest.approx(ratio, rel=1e-4) and s.phase_xi_alpha_deg == pytest.approx(phase, abs=1e-3)
