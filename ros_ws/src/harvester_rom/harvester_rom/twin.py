"""The digital twin (no ROS): the reduced model advanced window by window beside the full model.

Each committed full-model window (q, q', v at step n) makes the twin take one BDF2 step of its
reduced model over the same window, from the projection of the same initial state.  It then
compares: the instantaneous errors of q, v and power, and after every completed full-model cycle
the amplitudes, plunge-to-pitch ratio and phase of both models over the trailing cycles
(cycle_comparison: aero_struct.cycles.orbit_shape, the conventions of measure_cycle), so the
same figures can be recomputed from a recording.

Modes: `free` (the paper's comparison: the twin never sees the full state again) and
`assimilate` (every K windows the twin re-projects the measured structural state s = (q, q', v)
onto its basis, y = argmin |V_s y - (s - s_e)| by least squares, since the flow state is not
measured, and restarts its BDF2 history there).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from aero_struct.cycles import orbit_shape

from .compiled import PolynomialBDF2, warm_up

MODES = ("free", "assimilate")
NAN = float("nan")


@dataclass
class TwinStep:
    step: int
    tau: float
    s: np.ndarray  # the twin's (q, q', v) at this window, before any assimilation
    error_q: np.ndarray
    error_v: float
    error_power: float
    cycle: dict | None  # per-cycle comparison, when a full-model cycle completed at this window


class Twin:
    def __init__(self, rom, dt: float, alpha0: float, mode: str = "free", every: int = 10):
        if mode not in MODES:
            raise ValueError(f"unknown twin mode {mode!r}; choose one of {', '.join(MODES)}")
        self.rom, self.dt, self.mode, self.every = rom, dt, mode, int(every)
        system = rom.system
        self.rows = system.structure_indices()
        self.Vs = rom.basis.V[self.rows]
        self.s_eq = rom.basis.x_eq[self.rows]
        self.power = system.power
        self.stepper = PolynomialBDF2(rom.G, rom.Q, rom.initial_coordinates(alpha0), dt)
        warm_up()
        self.step = 0
        self.cycles = 0
        n_keep = int(4 * 2 * np.pi / 0.05 / dt) + 8  # four periods of the slowest structural mode kept
        self.hist = {k: deque(maxlen=n_keep) for k in ("t", "fa", "fx", "ra", "rx")}
        self.last_cross = None

    def state(self) -> np.ndarray:
        return self.rom.basis.states(self.stepper.x, self.rows)

    def start(self, tau: float, s_fom: np.ndarray) -> TwinStep:
        """The twin's state at step 0 (the projection of the initial state) against the full model's."""
        return self._compare(0, tau, self.state(), np.asarray(s_fom, dtype=float))

    def advance(self, step: int, tau: float, s_fom: np.ndarray) -> TwinStep:
        """One window: step the reduced model to `step` and compare with the full model there."""
        if step != self.step + 1:
            raise ValueError(f"window {step} follows window {self.step}: a window is missing")
        self.stepper.advance(1)
        self.step = step
        s_fom = np.asarray(s_fom, dtype=float)
        out = self._compare(step, tau, self.state(), s_fom)
        if self.mode == "assimilate" and step % self.every == 0:
            y_new = np.linalg.lstsq(self.Vs, s_fom - self.s_eq, rcond=None)[0]
            self.stepper.restart(y_new, tau)
        return out

    def _compare(self, step: int, tau: float, s: np.ndarray, s_fom: np.ndarray) -> TwinStep:
        h = self.hist
        prev_alpha = h["fa"][-1] if h["fa"] else None
        for k, val in zip(("t", "fa", "fx", "ra", "rx"), (tau, s_fom[1], s_fom[0], s[1], s[0])):
            h[k].append(val)
        cycle = None
        if prev_alpha is not None and prev_alpha < 0.0 <= s_fom[1]:
            if self.last_cross is not None:
                self.cycles += 1
                cycle = self._cycle(tau - self.last_cross)
            self.last_cross = tau
        return TwinStep(step, tau, s, s[0:3] - s_fom[0:3], float(s[6] - s_fom[6]),
                        float(self.power(s[6]) - self.power(s_fom[6])), cycle)

    def _cycle(self, period: float) -> dict:
        h = self.hist
        return cycle_comparison(*(np.array(h[k]) for k in ("t", "fa", "fx", "ra", "rx")), period)


def cycle_comparison(t, fom_alpha, fom_xi, rom_alpha, rom_xi, period: float) -> dict:
    """Both models over the trailing 2.2 full-model periods of the histories (at least one whole
    cycle of each): amplitudes, ratio and phase (aero_struct.cycles.orbit_shape), period."""
    sel = t >= t[-1] - 2.2 * period
    f = orbit_shape(t[sel], fom_alpha[sel], fom_xi[sel])
    r = orbit_shape(t[sel], rom_alpha[sel], rom_xi[sel])
    return {"fom_alpha": f.alpha, "rom_alpha": r.alpha, "fom_xi": f.xi, "rom_xi": r.xi,
            "fom_ratio_xi_alpha": f.ratio_xi_alpha, "rom_ratio_xi_alpha": r.ratio_xi_alpha,
            "fom_phase_xi_alpha_deg": f.phase_xi_alpha_deg, "rom_phase_xi_alpha_deg": r.phase_xi_alpha_deg,
            "fom_period": f.period, "rom_period": r.period}
