"""The flow model's table of modes (the paper's Table 1): the least damped structural modes of the
coupled Jacobian, told from the flow's convected modes by their scale-free structural
participation, and the transducer pole.
"""
from __future__ import annotations

import weakref

from aero_struct.coupled import CoupledSystem
from aero_struct.stability import Mode

from .spectrum import FlowEigen

#: ARPACK settings of the mode table and of the reduced model's basis: 10 eigenvalues about each
#: shift, 40 Arnoldi vectors, tolerance 1e-10.
TABLE_EIGEN = {"k": 10, "ncv": 40, "tol": 1e-10}
#: the shifts whose factorisations the kept FlowEigen of a flow model holds (arnoldi_eigen): the
#: three uncoupled frequencies and the transducer poles of a few load resistances at one U*
KEEP_SHIFTS = 8
_ARNOLDI: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def arnoldi_eigen(flow) -> FlowEigen:
    """The flow model's FlowEigen with the mode table's settings, kept with it: the mode table and
    the reduced model's Arnoldi path factorise each shift once per flow model (the last KEEP_SHIFTS
    kept; ARPACK's start vector is fixed, so a solve does not depend on the ones before it)."""
    if flow not in _ARNOLDI:
        _ARNOLDI[flow] = FlowEigen(flow, **TABLE_EIGEN, keep=KEEP_SHIFTS)
    return _ARNOLDI[flow]


#: Scale-free structural participation above which a mode carries the structure (the flow's convected
#: modes have < 1e-3; the coupled pairs of Table 1 have 0.02 to 0.95, measured on 96x32).
STRUCTURAL_MIN = 0.02


def mode_table(system: CoupledSystem, eigen=None, *, n_structural: int = 8, structural_min: float = STRUCTURAL_MIN,
               k: int = TABLE_EIGEN["k"], ncv: int | None = TABLE_EIGEN["ncv"], tol: float = TABLE_EIGEN["tol"]
               ) -> list[Mode]:
    """The data of the paper's Table 1: the least damped structural modes, then the transducer pole.

    Modes come from shift-invert Arnoldi about the uncoupled structural frequencies and, with a
    transducer, about -1/(U* r) on the real axis.  A mode is structural when its scale-free
    structural participation sum_{i in q, q'} |psi_i^* phi_i| / sum_i |psi_i^* phi_i| is at least
    structural_min; the transducer pole is the real mode of largest electrical participation.
    Returns at most n_structural structural modes (least damped first) plus the pole.
    """
    if eigen is not None:
        fe = eigen
    elif {"k": k, "ncv": ncv, "tol": tol} == TABLE_EIGEN:
        fe = arnoldi_eigen(system.aero)
    else:
        fe = FlowEigen(system.aero, k=k, ncv=ncv, tol=tol)
    shifts = fe.default_shifts(system)
    if system.transducer.j is not None:
        shifts = (*shifts, complex(-system.decay_rate))
    ms = fe.modes(system, shifts)
    table = [m for m in ms if m.participation["structural"] >= structural_min][:n_structural]
    if system.transducer.j is not None:
        real = [m for m in ms if m.type == "real"]
        if real:
            pole = max(real, key=lambda m: m.participation["electrical"])
            if pole not in table:
                table.append(pole)
    return table
