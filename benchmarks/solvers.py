"""The sparse solvers side by side on the flow model's BDF2 matrix (issue 16, item 2).

The matrix is the march's Newton matrix I - (2/3) dt J of the coupled system at its equilibrium
(default 96x32, M 0.1, U* 7, plunge, chi 0.2, r 1, dt 0.2).  For each solver: the factorisation
(median of 3), nnz(L+U) where the solver tells it, one solve (median over interleaved rounds of
40, so that the machine's drift falls on all alike), the relative residual |A x - b| / |b| and
the solution's relative difference from today's solve, and the solve's ratio against today's:

- SuperLU with today's options (euler_flow/linsolve.py): METIS order, plain solve (today's);
  the transposed solve; the geometric nested dissection, plain and transposed (the orders of
  before); scipy's default splu; today's order in single precision (docs/benchmarks.md: what it
  does to the march);
- MKL PARDISO through pypardiso, where it is importable (it is not among the pinned
  requirements: `pip install pypardiso` into the environment, or a --target folder on PYTHONPATH).

    .venv/bin/python benchmarks/solvers.py [--mesh 96x32] [--rounds 3]
"""
from __future__ import annotations

import aero_struct  # noqa: F401  # isort: skip  (before numpy: one BLAS thread, aero_struct/__init__.py)
import argparse
import statistics
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from aero_struct import CoupledSystem, SectionParams, Transducer
from euler_flow import EulerFlow
from euler_flow.linsolve import TUNED_OPTIONS, TunedLU, coupled_permutation


def median_time(fn, n: int) -> float:
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


class Single:
    """Today's order and options in single precision (the solution returned in double)."""

    def __init__(self, A, perm):
        self.perm = perm
        self.lu = spla.splu(A[perm][:, perm].tocsc().astype(np.float32), **TUNED_OPTIONS)
        self.nnz = self.lu.L.nnz + self.lu.U.nnz

    def solve(self, b):
        out = np.empty_like(b)
        out[self.perm] = self.lu.solve(np.ascontiguousarray(b[self.perm], dtype=np.float32))
        return out


class Default:
    """scipy's splu with its defaults (COLAMD, threshold 1.0)."""

    def __init__(self, A):
        self.lu = spla.splu(A)
        self.nnz = self.lu.L.nnz + self.lu.U.nnz

    def solve(self, b):
        return self.lu.solve(b)


class Pardiso:
    """MKL PARDISO (pypardiso: METIS order, one factorisation, then solves on it)."""

    def __init__(self, A):
        import pypardiso

        self.solver = pypardiso.PyPardisoSolver()
        self.A = sp.csr_matrix(A)
        self.solver.factorize(self.A)
        self.nnz = None

    def solve(self, b):
        return self.solver.solve(self.A, b)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mesh", default="96x32")
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    sec = SectionParams()
    fl = EulerFlow(sec, mach=0.10, mesh=a.mesh)
    S = CoupledSystem(sec, Transducer("plunge", 0.2, 1.0), fl, 7.0)
    A = (sp.identity(S.n, format="csc") - (2.0 * 0.2 / 3.0) * S.jacobian(S.equilibrium())).tocsc()
    metis = fl.coupled_factor.perm
    geometric = coupled_permutation(fl.flow_permutation("geometric"))
    makers = {
        "SuperLU, METIS order, plain solve (today's)": lambda: TunedLU(A, metis),
        "SuperLU, METIS order, transposed solve": lambda: TunedLU(A, metis, transposed=True),
        "SuperLU, geometric order, plain solve": lambda: TunedLU(A, geometric),
        "SuperLU, geometric order, transposed solve (the solver of before)": lambda: TunedLU(A, geometric,
                                                                                             transposed=True),
        "SuperLU, scipy's defaults": lambda: Default(A),
        "SuperLU, METIS order, single precision": lambda: Single(A, metis),
    }
    try:
        import pypardiso  # noqa: F401

        makers["MKL PARDISO (pypardiso)"] = lambda: Pardiso(A)
    except ImportError:
        print("MKL PARDISO: pypardiso is not importable here (not a pinned requirement): not measured")
    print(f"mesh {a.mesh}: the BDF2 matrix of the coupled system, n = {S.n}, nnz(A) = {A.nnz / 1e6:.2f} M")
    factors, t_factor = {}, {}
    for name, make in makers.items():
        t_factor[name] = median_time(make, 3)
        factors[name] = make()
    b = np.random.default_rng(1).standard_normal(S.n)
    ref = factors[next(iter(makers))].solve(b)
    t_solve = {name: [] for name in factors}
    for _ in range(a.rounds):
        for name, f in factors.items():
            t_solve[name].append(median_time(lambda: f.solve(b), 40))
    today = statistics.median(t_solve[next(iter(makers))])
    for name, f in factors.items():
        x = f.solve(b)
        relres = np.linalg.norm(A @ x - b) / np.linalg.norm(b)
        diff = np.linalg.norm(x - ref) / np.linalg.norm(ref)
        nnz = f"{f.nnz / 1e6:.2f} M" if getattr(f, "nnz", None) else "n/a"
        ts = t_solve[name]
        print(f"{name:<66s} factor {1e3 * t_factor[name]:7.1f} ms | nnz(L+U) {nnz:>7s} | solve "
              f"{1e3 * statistics.median(ts):6.2f} ms ({1e3 * min(ts):.2f}-{1e3 * max(ts):.2f}), ratio to today's "
              f"{statistics.median(ts) / today:.2f} | relres {relres:.1e} | x differs by {diff:.1e}")


if __name__ == "__main__":
    main()
