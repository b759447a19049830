"""Theodorsen's flap functions T1..T14 (NACA Report 496, 1935).

c is the hinge and a the elastic axis, both in semichords aft of mid-chord;
s_c = sqrt(1 - c^2), A_c = arccos c.  Only the functions the strip-theory loads use
are returned (T2 = T6, T14 is unused by the loads).
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TheodorsenT:
    T1: float
    T3: float
    T4: float
    T5: float
    T7: float
    T8: float
    T9: float
    T10: float
    T11: float
    T12: float
    T13: float


def theodorsen_functions(c: float, a: float) -> TheodorsenT:
    """T-functions for hinge c and elastic axis a:

    T1  = -(1/3) s (2 + c^2) + c A
    T3  = -(1/8 + c^2) A^2 + (1/4) c s A (7 + 2c^2) - (1/8)(1 - c^2)(5c^2 + 4)
    T4  = -A + c s
    T5  = -(1 - c^2) - A^2 + 2 c s A
    T7  = -(1/8 + c^2) A + (1/8) c s (7 + 2c^2)
    T8  = -(1/3) s (2c^2 + 1) + c A
    T9  = (1/2) [ (1/3) s^3 + a T4 ]
    T10 = s + A
    T11 = A (1 - 2c) + s (2 - c)
    T12 = s (2 + c) - A (2c + 1)
    T13 = (1/2) [ -T7 - (c - a) T1 ]
    """
    s = math.sqrt(1.0 - c * c)
    A = math.acos(c)
    T1 = -(1.0 / 3.0) * s * (2.0 + c * c) + c * A
    T3 = (-(1.0 / 8.0 + c * c) * A * A + 0.25 * c * s * A * (7.0 + 2.0 * c * c)
          - (1.0 / 8.0) * (1.0 - c * c) * (5.0 * c * c + 4.0))
    T4 = -A + c * s
    T5 = -(1.0 - c * c) - A * A + 2.0 * c * s * A
    T7 = -(1.0 / 8.0 + c * c) * A + (1.0 / 8.0) * c * s * (7.0 + 2.0 * c * c)
    T8 = -(1.0 / 3.0) * s * (2.0 * c * c + 1.0) + c * A
    T9 = 0.5 * ((1.0 / 3.0) * s**3 + a * T4)
    T10 = s + A
    T11 = A * (1.0 - 2.0 * c) + s * (2.0 - c)
    T12 = s * (2.0 + c) - A * (2.0 * c + 1.0)
    T13 = 0.5 * (-T7 - (c - a) * T1)
    return TheodorsenT(T1, T3, T4, T5, T7, T8, T9, T10, T11, T12, T13)
