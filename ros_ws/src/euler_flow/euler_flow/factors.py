"""The flow model's library of Newton factorisations, matched to the motion.

A factorisation of the BDF2 matrix I - gamma J costs about 60 solves on 96x32, and a limit cycle
revisits its states.  FactorLibrary keeps the factorisations made so far, each with the motion of
its linearisation point, and hands Newton the one linearised nearest to the motion of the step
about to be taken; once the library covers the cycle, the march stops refactorising (march.py has
the measured gain).  The flow model's march (march.py) and its co-simulation partition
(aero_struct.cosim.FlowPartition, through EulerFlow.factor_library) both use it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


def motion_key(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """The motion a kept factorisation is matched on: (alpha, delta, xi', alpha').  Angles and rates
    of one scale (b/tau is an incidence in rad for the plunge rate); the plunge itself does not
    change the flow's Jacobian."""
    return np.array([q[1], q[2], qd[0], qd[1]], dtype=float)


@dataclass
class _Kept:
    x_J: np.ndarray
    key: np.ndarray
    gamma: float
    lu: object
    eta: float


class FactorLibrary:
    """Newton's factorisations of I - gamma J(x_J) made so far (at most `capacity`, oldest dropped),
    each with the motion key of its linearisation point.

    select(q, qd, newton) hands Newton the kept factor of its gamma whose key is nearest to the motion
    (q, q'), when it is less than half as far as the one Newton holds (hysteresis: no flapping
    between neighbours); each factor keeps its own contraction estimate eta.
    """

    def __init__(self, capacity: int = 16):
        if int(capacity) < 1:
            raise ValueError(f"the capacity must be >= 1 (the factor in use), got {capacity}")
        self.capacity = int(capacity)
        self.kept: list[_Kept] = []
        self.current: int | None = None

    def add(self, x_J: np.ndarray, q: np.ndarray, qd: np.ndarray, newton) -> None:
        """Keep the factor Newton has just made at x_J, linearised at the motion (q, q')
        (newton.eta is already its own)."""
        self.kept.append(_Kept(np.array(x_J, dtype=float), motion_key(q, qd), float(newton.gamma), newton.lu,
                               newton.eta))
        if len(self.kept) > self.capacity:
            self.kept.pop(0)
        self.current = len(self.kept) - 1

    def select(self, q: np.ndarray, qd: np.ndarray, newton) -> None:
        if not self.kept or newton.lu is None:
            return
        key = motion_key(q, qd)
        d = np.array([np.linalg.norm(k.key - key) if k.gamma == newton.gamma else np.inf for k in self.kept])
        best = int(np.argmin(d))
        here = d[self.current] if self.current is not None and newton.lu is self.kept[self.current].lu else np.inf
        if best != self.current and d[best] < 0.5 * here:
            if self.current is not None:
                self.kept[self.current].eta = newton.eta
            self.current = best
            newton.lu, newton.eta = self.kept[best].lu, self.kept[best].eta

    def held_point(self, newton, last_point: np.ndarray) -> np.ndarray:
        """x_J of the factor Newton holds: a kept one's, else last_point (Newton's last linearisation)."""
        c = self.current
        if c is not None and newton.lu is self.kept[c].lu:
            return self.kept[c].x_J
        return last_point

    def arrays(self, n: int) -> dict:
        """The kept linearisation points, for a checkpoint (restore rebuilds the factors)."""
        k = self.kept
        return {"lib_x": np.array([e.x_J for e in k]).reshape(len(k), n),
                "lib_key": np.array([e.key for e in k]).reshape(len(k), -1) if k else np.zeros((0, 4)),
                "lib_gamma": np.array([e.gamma for e in k]), "lib_eta": np.array([e.eta for e in k]),
                "lib_current": np.array(-1 if self.current is None else self.current)}

    def restore(self, cp: dict, rebuild: Callable[[np.ndarray, float], object]) -> None:
        self.kept = [_Kept(x, k, float(g), rebuild(x, float(g)), float(e))
                     for x, k, g, e in zip(cp["lib_x"], cp["lib_key"], cp["lib_gamma"], cp["lib_eta"])]
        c = int(cp["lib_current"])
        self.current = None if c < 0 else c
