"""The shape of an orbit: plunge-to-pitch amplitude ratio and phase (paper section 4.8).

The orbit shape of a history is aero_struct.cycles.orbit_shape (the conventions of measure_cycle):
whole cycles between the first and last upward zero crossings of alpha inside the last
``window`` time units; amplitudes half the peak-to-peak over that span; with omega = 2 pi / period
and x(t) ~ Re(X e^{i omega t}), the first harmonic X = int x e^{-i omega t} dt over the span and

    ratio = amp(xi) / amp(alpha),     phase = arg(X_xi / X_alpha)  (degrees, positive: xi leads).

For an eigenvector (x = 2 Re(phi z), z ~ e^{lambda t}) the same quantities are
ratio = |phi_xi| / |phi_alpha| and phase = arg(phi_xi / phi_alpha).
"""
from __future__ import annotations

import numpy as np

from aero_struct.cycles import OrbitShape, orbit_shape

__all__ = ["OrbitShape", "eigenvector_shape", "orbit_shape"]


def eigenvector_shape(phi: np.ndarray) -> tuple[float, float]:
    """(|phi_xi| / |phi_alpha|, arg(phi_xi / phi_alpha) in degrees) of a right eigenvector."""
    if abs(phi[1]) == 0.0:
        return float("nan"), float("nan")
    r = phi[0] / phi[1]
    return float(abs(r)), float(np.degrees(np.angle(r)))
