"""The flow model's linear flutter boundary: the scan and Illinois rule of
aero_struct.stability.flutter_boundary on shift-invert eigenvalues about one fixed shift, and a
check of the other structural modes at the boundary found.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from aero_struct.coupled import CoupledSystem
from aero_struct.stability import flutter_boundary as _boundary

from .spectrum import FlowEigen, uncoupled_frequencies


def coalescence_shift(system: CoupledSystem) -> complex:
    """i (omega_xi + omega_alpha) / 2 at the system's U*: between the uncoupled plunge and pitch
    frequencies, where the bending-torsion flutter pair lives (paper Table 2: 0.084 at U* = 6.3
    between 0.032 and 0.159)."""
    w = uncoupled_frequencies(system)
    return 0.5j * (w[0] + w[1])


#: the verification spectrum of flutter_boundary: modes per shift, Arnoldi vectors, tolerance
VERIFY_K, VERIFY_NCV, VERIFY_TOL = 3, 14, 1e-8


def flutter_boundary(
    flow,
    section,
    transducer,
    u_lo: float = 5.5,
    u_hi: float = 10.0,
    du: float = 0.5,
    tol: float = 1e-6,
    *,
    shifts=None,
    u_ref: float | None = None,
    k: int = 4,
    ncv: int | None = 20,
    verify: bool = True,
    eigen: FlowEigen | None = None,
):
    """Linear flutter boundary of the flow model: aero_struct.stability.flutter_boundary (scan in
    du, then the Illinois rule to tol in U*) on shift-invert eigenvalues.

    The shifts are held fixed over the whole search, so the factorisation of R_w - sigma I and the
    solves Z^-1 C of each shift are made once, and each spectrum costs only its Arnoldi solves
    (ARPACK restarted at each shift from the previous leading Ritz vector).  Default: the one shift
    coalescence_shift at u_ref (default the scan's start), with the k eigenvalues nearest to it.
    verify: at the boundary found, the modes nearest the three uncoupled structural frequencies
    (VERIFY_K about each, ARPACK tolerance VERIFY_TOL: only the sign of their damping matters) must
    not include an oscillatory one less stable than the one found (else the result says so).  About
    the search's own shift nothing is less stable, by construction.
    """
    fe = eigen if eigen is not None else FlowEigen(flow, k=k, ncv=ncv, tol=1e-10)
    if shifts is None:
        shifts = (coalescence_shift(CoupledSystem(section, transducer, flow, u_lo if u_ref is None else u_ref)),)
    res = _boundary(lambda u: CoupledSystem(section, transducer, flow, u), u_lo, u_hi, du, tol,
                    spectrum=fe.as_spectrum(shifts, warm_start=True))
    if verify and res.ustar_f is not None:
        at = CoupledSystem(section, transducer, flow, res.ustar_f)
        check = FlowEigen(flow, k=VERIFY_K, ncv=VERIFY_NCV, tol=VERIFY_TOL)
        full = check.spectrum(at, check.default_shifts(at)).eigenvalues
        osc = full[(full.imag > 1e-3) & (np.abs(full - res.eigenvalue) > 1e-6)]
        if osc.size and osc.real.max() > 1e-8:
            worst = osc[np.argmax(osc.real)]
            res = replace(res, message=f"another oscillatory mode is unstable at the boundary: {worst:.6g}")
    return res
