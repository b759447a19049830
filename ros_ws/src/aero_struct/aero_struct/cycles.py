"""Limit-cycle measurement over whole cycles in the last `window` time units.

Cycles are cut between upward zero crossings of alpha (linearly interpolated)
inside the window only, never over the whole record, so a transient overshoot on
the way up to the cycle is never reported.  Over the span of whole cycles:

* amplitudes are half the peak-to-peak (extrema refined by the parabola through the
  three samples around each discrete extremum);
* mean power is the trapezoidal time-average of the instantaneous power, with the
  end values interpolated at the crossings;
* the period is the span divided by the number of cycles;
* ratio_xi_alpha = amplitude(xi) / amplitude(alpha), and phase_xi_alpha_deg is the
  phase of the first harmonic of xi relative to that of alpha, with
  x(t) ~ Re(X e^{i w t}): positive when xi leads alpha;
* status: 'settled' when the per-cycle alpha amplitudes of the last four cycles agree
  to settle_rtol (max - min over their mean), else 'decayed' when the per-cycle
  amplitude of the last cycle is below that of the first in the window, else
  'growing'.  A window with fewer than five crossings, or a motion below
  `rest_amplitude`, is reported as decayed.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

#: Relative agreement of the last four cycles for 'settled' (issue 2).
SETTLE_RTOL = 1e-4
#: Below this pitch amplitude (rad) the section is at rest.
REST_AMPLITUDE = 1e-9


@dataclass(frozen=True)
class CycleMeasure:
    alpha: float
    xi: float
    delta: float
    v: float
    power: float
    power_common: float
    period: float
    omega: float
    ratio_xi_alpha: float
    phase_xi_alpha_deg: float
    status: str
    cycles: int
    t_start: float
    t_end: float
    alpha_max_record: float

    def as_dict(self) -> dict:
        return asdict(self)


def upward_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Times of upward zero crossings of y, interpolated linearly between samples."""
    k = np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


def _refined_extremum(t: np.ndarray, y: np.ndarray, i: int) -> float:
    """Vertex value of the parabola through samples i-1, i, i+1 (y[i] at an end)."""
    if i <= 0 or i >= len(y) - 1:
        return float(y[i])
    h1, h2 = t[i] - t[i - 1], t[i + 1] - t[i]
    d1, d2 = (y[i] - y[i - 1]) / h1, (y[i + 1] - y[i]) / h2
    curv = (d2 - d1) / (h1 + h2)
    slope = (d1 * h2 + d2 * h1) / (h1 + h2)
    if curv == 0.0 or abs(slope / (2.0 * curv)) > max(h1, h2):
        return float(y[i])
    return float(y[i] - slope * slope / (4.0 * curv))


def half_peak_to_peak(t: np.ndarray, y: np.ndarray) -> float:
    return 0.5 * (_refined_extremum(t, y, int(np.argmax(y))) - _refined_extremum(t, y, int(np.argmin(y))))


def _span(t: np.ndarray, y: np.ndarray, ta: float, tb: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples of y on [ta, tb] with the end values interpolated at ta and tb."""
    inside = (t > ta) & (t < tb)
    ts = np.r_[ta, t[inside], tb]
    ys = np.r_[np.interp(ta, t, y), y[inside], np.interp(tb, t, y)]
    return ts, ys


def _first_harmonic(t: np.ndarray, y: np.ndarray, omega: float) -> complex:
    """X with y ~ Re(X e^{i omega t}) over whole cycles (trapezoidal projection)."""
    return complex(np.trapezoid(y * np.exp(-1j * omega * t), t))


def _phase(alpha_span, xi_span, omega: float) -> float:
    """arg(X_xi / X_alpha) in degrees: positive when xi leads."""
    return float(np.degrees(np.angle(_first_harmonic(*xi_span, omega) / _first_harmonic(*alpha_span, omega))))


@dataclass(frozen=True)
class OrbitShape:
    ratio_xi_alpha: float
    phase_xi_alpha_deg: float
    alpha: float
    xi: float
    period: float
    cycles: int

    def as_dict(self) -> dict:
        return asdict(self)


def orbit_shape(t: np.ndarray, alpha: np.ndarray, xi: np.ndarray, window: float | None = None) -> OrbitShape:
    """Plunge-to-pitch amplitude ratio and phase over whole cycles in the last `window` (all of the
    record by default), in the conventions of measure_cycle; NaN with fewer than two crossings."""
    t, alpha, xi = (np.asarray(a, dtype=float) for a in (t, alpha, xi))
    if window is not None:
        sel = t >= t[-1] - window - 1e-9 * max(1.0, abs(t[-1]))
        t, alpha, xi = t[sel], alpha[sel], xi[sel]
    c = upward_crossings(t, alpha)
    if len(c) < 2:
        nan = float("nan")
        return OrbitShape(nan, nan, half_peak_to_peak(t, alpha), half_peak_to_peak(t, xi), nan, 0)
    ta, tb = float(c[0]), float(c[-1])
    period = (tb - ta) / (len(c) - 1)
    sa, sx = _span(t, alpha, ta, tb), _span(t, xi, ta, tb)
    amp_a, amp_x = half_peak_to_peak(*sa), half_peak_to_peak(*sx)
    return OrbitShape(amp_x / amp_a, _phase(sa, sx, 2.0 * np.pi / period), amp_a, amp_x, period, len(c) - 1)


def measure_cycle(
    t: np.ndarray,
    alpha: np.ndarray,
    xi: np.ndarray,
    delta: np.ndarray,
    v: np.ndarray,
    power: np.ndarray,
    window: float,
    common_factor: float,
    settle_rtol: float = SETTLE_RTOL,
) -> CycleMeasure:
    """Measure the cycle in the last `window` time units of a record (see module doc)."""
    t = np.asarray(t, dtype=float)
    if not 0.0 < window <= t[-1] - t[0] + 1e-9 * max(1.0, abs(t[-1])):
        raise ValueError(f"window {window:g} must be > 0 and no longer than the record ({t[-1] - t[0]:g})")
    sel = t >= t[-1] - window - 1e-9 * max(1.0, abs(t[-1]))
    tw = t[sel]
    series = {name: np.asarray(y, dtype=float)[sel] for name, y in
              (("alpha", alpha), ("xi", xi), ("delta", delta), ("v", v), ("power", power))}
    alpha_max_record = float(np.max(np.abs(alpha)))
    crossings = upward_crossings(tw, series["alpha"])
    amp_window = half_peak_to_peak(tw, series["alpha"])
    if len(crossings) < 2 or amp_window < REST_AMPLITUDE:
        return CycleMeasure(
            alpha=amp_window, xi=half_peak_to_peak(tw, series["xi"]), delta=half_peak_to_peak(tw, series["delta"]),
            v=half_peak_to_peak(tw, series["v"]), power=float(np.mean(series["power"])),
            power_common=float(np.mean(series["power"])) * common_factor, period=float("nan"), omega=float("nan"),
            ratio_xi_alpha=float("nan"), phase_xi_alpha_deg=float("nan"), status="decayed", cycles=0,
            t_start=float(tw[0]), t_end=float(tw[-1]), alpha_max_record=alpha_max_record,
        )
    ta, tb = float(crossings[0]), float(crossings[-1])
    n_cycles = len(crossings) - 1
    period = (tb - ta) / n_cycles
    omega = 2.0 * np.pi / period
    spans = {name: _span(tw, y, ta, tb) for name, y in series.items()}
    amps = {name: half_peak_to_peak(*spans[name]) for name in ("alpha", "xi", "delta", "v")}
    ts, ps = spans["power"]
    mean_power = float(np.trapezoid(ps, ts) / (tb - ta))
    phase = _phase(spans["alpha"], spans["xi"], omega)

    per_cycle = np.array([half_peak_to_peak(*_span(tw, series["alpha"], crossings[k], crossings[k + 1]))
                          for k in range(n_cycles)])
    last4 = per_cycle[-4:]
    if n_cycles >= 4 and (last4.max() - last4.min()) <= settle_rtol * last4.mean():
        status = "settled"
    elif per_cycle[-1] < per_cycle[0]:
        status = "decayed"
    else:
        status = "growing"
    return CycleMeasure(
        alpha=amps["alpha"], xi=amps["xi"], delta=amps["delta"], v=amps["v"],
        power=mean_power, power_common=mean_power * common_factor,
        period=period, omega=omega,
        ratio_xi_alpha=amps["xi"] / amps["alpha"], phase_xi_alpha_deg=phase,
        status=status, cycles=n_cycles, t_start=ta, t_end=tb, alpha_max_record=alpha_max_record,
    )


#: The figures by which a model is judged against another (amplitudes, power, period, orbit shape).
COMPARED = ("alpha", "xi", "delta", "v", "power", "period", "ratio_xi_alpha", "phase_xi_alpha_deg")


def differences(model: dict, reference: dict, keys=COMPARED) -> dict:
    """Percent differences of `model` from `reference` (CycleMeasure.as_dict() of each); the phase
    as a difference in degrees."""
    return {k: (model[k] - reference[k] if k == "phase_xi_alpha_deg" else 100.0 * (model[k] / reference[k] - 1.0))
            for k in keys}
