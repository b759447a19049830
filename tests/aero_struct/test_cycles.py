"""Rung 5, the measurement: whole cycles in the last window only, on signals with known answers."""
import numpy as np
import pytest

from aero_struct.cycles import measure_cycle, upward_crossings

DT = 0.2
T = np.arange(0.0, 3000.0 + DT / 2, DT)
W = 2 * np.pi / 74.3


def _measure(alpha, xi, v, chi=0.2, r=1.0, window=1000.0):
    return measure_cycle(T, alpha, xi, 0.1 * alpha, v, chi * v**2 / r, window, common_factor=0.04)


def test_sinusoids_are_measured_exactly():
    a, x, vv, phi = 0.05, 0.13, 0.067, np.radians(9.6)
    m = _measure(a * np.sin(W * T), x * np.sin(W * T + phi), vv * np.cos(W * T))
    # parabolic refinement of the extrema: error O((w dt)^4) ~ 1e-8 relative
    assert m.alpha == pytest.approx(a, rel=1e-6)
    assert m.xi == pytest.approx(x, rel=1e-6)
    assert m.v == pytest.approx(vv, rel=1e-6)
    assert m.period == pytest.approx(74.3, rel=1e-6)
    assert m.ratio_xi_alpha == pytest.approx(x / a, rel=1e-6)
    assert m.phase_xi_alpha_deg == pytest.approx(9.6, abs=1e-4)  # positive: xi leads
    assert m.power == pytest.approx(0.2 * vv**2 / 2, rel=1e-6)  # <chi v^2/r> over whole cycles
    assert m.power_common == pytest.approx(0.04 * m.power, rel=1e-15)
    assert m.status == "settled"
    assert m.t_start >= 2000.0 - 1e-9 and m.t_end <= 3000.0
    assert m.cycles == int((m.t_end - m.t_start) / 74.3 + 0.5)


def test_transient_overshoot_is_not_reported():
    envelope = 0.05 * (1 + 0.3 * np.exp(-T / 150.0) * (T / 150.0) * np.e)  # peaks at tau = 150, 30 % over
    alpha = envelope * np.sin(W * T)
    m = _measure(alpha, 2.5 * alpha, 1.2 * alpha)
    assert m.alpha_max_record > 1.25 * 0.05
    # inside the last 1000 the envelope is 0.05 (1 + 0.3 e x e^-x), x >= 13.3: below 2e-5 relative
    assert m.alpha == pytest.approx(0.05, rel=2e-5)
    assert m.status == "settled"


@pytest.mark.parametrize("rate, status", [(-1e-3, "decayed"), (1e-3, "growing")])
def test_decaying_and_growing_records(rate, status):
    alpha = 0.05 * np.exp(rate * T) * np.sin(W * T)
    assert _measure(alpha, alpha, alpha).status == status


def test_a_record_at_rest_is_decayed():
    z = np.zeros_like(T)
    m = _measure(z, z, z)
    assert m.status == "decayed" and m.alpha == 0.0 and m.cycles == 0


def test_window_longer_than_the_record_is_refused():
    s = np.sin(W * T)
    with pytest.raises(ValueError, match=r"window 3500 must be > 0 and no longer than the record \(3000\)"):
        _measure(s, s, s, window=3500.0)


def test_crossings_are_interpolated():
    t = np.linspace(0, 10, 11)
    np.testing.assert_allclose(upward_crossings(t, t - 4.5), [4.5])
