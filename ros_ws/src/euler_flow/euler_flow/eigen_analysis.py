"""The flow model's eigen-analysis behind the aerodynamic-model contract (EulerFlow.eigen_analysis):
the flutter boundary (the Hopf point of hopf.py, or where Newton cannot start or converge the
scan of flutter.py), the mode table (modes.py) and the reduced model's eigensolver
(spectrum.FlowEigen.eigensolver), all on the bordered solves of shift_invert.py.
aero_struct.stability.DenseEigenAnalysis is the same face for a small model.
"""
from __future__ import annotations

from dataclasses import replace

from aero_struct.section import FREEDOMS

from .continuation import ContinuationError, continued_eigenpairs, reference
from .flutter import flutter_boundary
from .hopf import HopfError, HopfSolver, hopf_boundary
from .modes import TABLE_EIGEN, arnoldi_eigen, mode_table
from .spectrum import FlowEigen


class FlowEigenAnalysis:
    #: the flutter scan (low, high, step) in U*: a spectrum costs seconds, so the scan is coarse about
    #: the expected boundary and the Illinois rule refines it
    scan = (5.5, 10.0, 0.5)
    #: the flutter search's tolerance in U*
    tol = 1e-6

    def __init__(self, flow):
        self.flow = flow
        self._hopf = None

    #: the flutter search's eigenvalues about its shift (k, ncv): with the wake far field 12, since its
    #: loop modes (docs/euler_model.md, Far field) can be the 4 nearest to the shift (16x6 and 32x10
    #: from U* 4: no flutter found with 4)
    search_k = {"wake": (12, 40)}

    def flutter_boundary(self, section, transducer, u_lo: float, u_hi: float, du: float):
        """The Hopf point (hopf.hopf_boundary; its centres kept for the next call on this analysis);
        where it fails, the scan in du over [u_lo, u_hi] refined to tol, with the reason in
        result.search."""
        if self._hopf is None:
            self._hopf = HopfSolver(self.flow)
        try:
            return hopf_boundary(self.flow, section, transducer, u_lo, u_hi, solver=self._hopf)[0]
        except HopfError as err:
            k, ncv = self.search_k.get(self.flow.flow.far_field, (4, 20))
            res = flutter_boundary(self.flow, section, transducer, u_lo, u_hi, du, tol=self.tol, k=k, ncv=ncv)
            return replace(res, search={"method": "scan", "hopf_failed": str(err)})

    def mode_table(self, system):
        return mode_table(system)

    def eigensolver(self, freedoms: tuple[str, ...] = FREEDOMS, transducer_pole: bool = False,
                    real_modes: bool = False, pairs: int = 2, widen: int = 1):
        """The reduced model's eigensolver: the structural modes of the baseline at the system's U*
        (FlowEigen with the mode table's ARPACK settings about the named freedoms' uncoupled
        frequencies, made once per flow model and U*) continued to the system's transducer
        (continuation.py): the pairs, and the real modes with real_modes (a basis with the lag
        mode) and the transducer pole with transducer_pole, for a basis of `pairs` eligible pairs;
        where that fails, FlowEigen's own solve about the same shifts (and the pole).  widen > 1:
        the Arnoldi solve alone with widen times the eigenvalues about each shift (a basis of more
        pairs than the reference holds: on 96x32 at U* 8, 10 about the plunge and pitch frequencies
        hold 3 eligible pairs, 20 hold 4).  solve.method says which served the last call;
        solve.structural_shifted(system, sigma) gives the bordered solves at sigma for right-hand
        sides that vanish in the flow's states (the reduced model's forced pair) on the reference's
        centres (continuation.StructuralSolves), or where none serves sigma on a factorisation
        (EulerFlow.shifted_solver)."""
        if widen > 1:
            k = TABLE_EIGEN["k"] * widen
            wide = FlowEigen(self.flow, k=k, ncv=max(TABLE_EIGEN["ncv"], 2 * k + 1), tol=TABLE_EIGEN["tol"])
            solve = wide.eigensolver(transducer_pole=transducer_pole, freedoms=freedoms)
            solve.method = f"arnoldi (k = {k})"
            return solve
        arnoldi = arnoldi_eigen(self.flow).eigensolver(transducer_pole=transducer_pole, freedoms=freedoms)

        def solve(system):
            try:
                ref = reference(self.flow, system.section, system.ustar, tuple(freedoms), TABLE_EIGEN, real_modes)
                out = continued_eigenpairs(ref, system, pairs, pole=transducer_pole)
                solve.method = "continuation"
                return out
            except ContinuationError as err:
                solve.method = f"arnoldi (continuation: {err})"
                return arnoldi(system)

        def structural_shifted(system, sigma):
            try:
                ref = reference(self.flow, system.section, system.ustar, tuple(freedoms), TABLE_EIGEN, real_modes)
                solves = ref.structural_solves(system, sigma)
            except ContinuationError:
                solves = None
            return solves if solves is not None else self.flow.shifted_solver(system, sigma)

        solve.method = None
        solve.structural_shifted = structural_shifted
        return solve
