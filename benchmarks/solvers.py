"""The sparse solvers side by side on the flow model's BDF2 matrix (issue 16, item 2).

The matrix is the march's Newton matrix I - (2/3) dt J of the coupled system at its equilibrium
(default 96x32, M 0.1, U* 7, plunge, chi 0.2, r 1, dt 0.2).  For each solver: the factorisation
(median of 3), nnz(L+U) where the solver tells it, one solve (median over interleaved rounds of
40, so that the machine's drift falls on all alike), the relative residual |A x - b| / |b| and
the solution's relative difference from today's solve, and the solve's ratio against today's:

- SuperLU with today's options (euler_flow/linsolve.py): METIS order, plain solve, with the wake
  far field's inflow or the point vortex's circulation term split off (today's; the wake first);
  for those far fields, the whole matrix (the wake last: before); the transposed solve; the geometric nested
  dissection, plain and transposed (the orders of before); scipy's default splu; the METIS order
  of the whole matrix in single precision (docs/benchmarks.md: what it does to the march);
- the matrix's own structure: block tridiagonal in the radial direction (RadialThomas);
- MKL PARDISO through pypardiso and MUMPS through python-mumps, where they are importable (neither
  is among the pinned requirements: pypardiso with its MKL runtime is 1.2 GB in a venv, and
  python-mumps has no wheel: it builds against a system MUMPS, e.g. Debian's libmumps-seq-dev).

    .venv/bin/python benchmarks/solvers.py [--mesh 96x32] [--rounds 3] [--far-field F]

With --adjoint: the adjoint solve Z^H y = b of the complex flow block Z = R_w - sigma I of the
shift-invert solves (the default far field, sigma = i omega_F of the baseline), both ways in one
process: today's plain solve of the factor the forward solves use, conjugated (euler_flow/linsolve.py),
against the factor of P Z P^T made for the adjoint solves as before (its factorisation and its
H solve); and the number of adjoint solves that the second factor would need to repay itself.

    .venv/bin/python benchmarks/solvers.py --adjoint [--mesh 96x32] [--rounds 3] [--far-field F]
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
from euler_flow.linsolve import TUNED_OPTIONS, TunedFactory, TunedLU, coupled_permutation, flow_permutation
from euler_flow.params import FAR_FIELDS, FlowParams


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


class RadialThomas:
    """The matrix's own structure: block tridiagonal in the radial direction, each block `rings`
    cell rings whole (their periodic wrap inside the block; the stencil reaches j +- 2, so two rings
    a block), solved by the block Thomas algorithm on dense blocks, with the structural and
    electrical unknowns as a bordered Schur complement (flow model with the free-stream far field:
    no wake states).  Factor: D'_k = D_k - L_k D'_{k-1}^-1 U_{k-1}, kept as the inverses D'_k^-1 and
    W_k = D'_k^-1 U_k, so a solve is two dense matrix-vector products and one sparse one a block."""

    def __init__(self, A, ni: int, ncj: int, n_before: int = 6, rings: int = 2):
        n = A.shape[0]
        nf = 4 * ni * ncj
        if n_before + nf + 1 != n:
            raise ValueError("RadialThomas: a flow model with wake states is not measured")
        ids = np.arange(ni * ncj).reshape(ni, ncj)
        # the flow unknowns of each block (counted within the flow vector w)
        self.blocks = [(4 * ids[:, j: j + rings].ravel()[:, None] + np.arange(4)).ravel() for j in range(0, ncj, rings)]
        self.s = np.r_[np.arange(n_before), n - 1]
        self.n, self.n_before = n, n_before
        A = sp.csr_matrix(A)
        Af = A[n_before: n - 1][:, n_before: n - 1]
        D = [Af[b][:, b].toarray() for b in self.blocks]
        self.L = [Af[self.blocks[k]][:, self.blocks[k - 1]].tocsr() for k in range(1, len(self.blocks))]
        U = [Af[self.blocks[k]][:, self.blocks[k + 1]].toarray() for k in range(len(self.blocks) - 1)]
        self.Dinv, self.W = [], []
        for k in range(len(self.blocks)):
            Dk = D[k] if k == 0 else D[k] - self.L[k - 1] @ self.W[k - 1]
            self.Dinv.append(np.linalg.inv(Dk))
            if k < len(self.blocks) - 1:
                self.W.append(self.Dinv[k] @ U[k])
        self.B = A[:, self.s].toarray()[np.r_[n_before: n - 1]]  # flow rows, bordered columns
        self.C = A[self.s][:, n_before: n - 1]
        self.FinvB = np.column_stack([self._flow(self.B[:, c]) for c in range(self.s.size)])
        self.S = np.linalg.inv(A[self.s][:, self.s].toarray() - self.C @ self.FinvB)
        self.nnz = sum(d.size for d in self.Dinv) + sum(w.size for w in self.W)

    def _flow(self, bf):
        y = []
        for k, Dinv in enumerate(self.Dinv):
            rhs = bf[self.blocks[k]]
            y.append(Dinv @ (rhs if k == 0 else rhs - self.L[k - 1] @ y[-1]))
        for k in range(len(y) - 2, -1, -1):
            y[k] = y[k] - self.W[k] @ y[k + 1]
        out = np.empty(bf.size)
        for k, yk in enumerate(y):
            out[self.blocks[k]] = yk
        return out

    def solve(self, b):
        bf = b[self.n_before: self.n - 1]
        y = self._flow(bf)
        xs = self.S @ (b[self.s] - self.C @ y)
        out = np.empty(self.n)
        out[self.n_before: self.n - 1] = y - self.FinvB @ xs
        out[self.s] = xs
        return out


class Pardiso:
    """MKL PARDISO (pypardiso: METIS order, MKL's threads on all cores, one factorisation, then
    solves on it).  The solves call PARDISO's phase 33 directly: pypardiso's solve() compares the
    matrix with the factorised one at every call."""

    def __init__(self, A):
        import pypardiso

        self.solver = pypardiso.PyPardisoSolver()
        self.A = sp.csr_matrix(A)
        self.A.sort_indices()
        self.solver.factorize(self.A)
        self.solver.set_phase(33)
        self.nnz = self.solver.get_iparm(18)

    def solve(self, b):
        return self.solver._call_pardiso(self.A, b).ravel()


class Mumps:
    """MUMPS through python-mumps (its own ordering choice, 'auto'; partial pivoting threshold 0.01)."""

    def __init__(self, A):
        import mumps

        self.ctx = mumps.Context()
        self.ctx.factor(sp.csc_matrix(A), ordering="auto")
        self.nnz = None

    def solve(self, b):
        return self.ctx.solve(b)


def adjoint(mesh: str, rounds: int, far_field: str) -> None:
    fl = EulerFlow(SectionParams(), mach=0.10, mesh=mesh, far_field=far_field)
    sigma = 1j * 0.0866
    Z = (sp.csc_matrix(fl.jacobian_blocks(fl.w_s, np.zeros(3), np.zeros(3))["R_w"], dtype=complex)
         - sigma * sp.identity(fl.n, dtype=complex, format="csc")).tocsc()
    lu = fl.flow_factor(Z)
    other = TunedFactory(fl.flow_factor.perm, not lu.transposed, fl.flow_factor.split)  # a factor of P Z P^T
    t_second = median_time(lambda: other(Z), 3)
    second = other(Z)

    def before(b):
        return second.solve(b, trans="H")

    rng = np.random.default_rng(1)
    b = rng.standard_normal(fl.n) + 1j * rng.standard_normal(fl.n)
    ts = {"today": [], "before": []}
    for _ in range(rounds):
        ts["today"].append(median_time(lambda: lu.solve(b, trans="H"), 40))
        ts["before"].append(median_time(lambda: before(b), 40))
    x, x0 = lu.solve(b, trans="H"), before(b)
    res = {k: np.linalg.norm(Z.conj().T @ v - b) / np.linalg.norm(b) for k, v in (("today", x), ("before", x0))}
    t, t0 = statistics.median(ts["today"]), statistics.median(ts["before"])
    print(f"mesh {mesh}, {fl.flow.far_field} far field: Z = R_w - {sigma.imag:g}i I, n = {fl.n}")
    print(f"  adjoint solve, plain solve of the forward factor (today's)  {1e3 * t:6.2f} ms "
          f"({1e3 * min(ts['today']):.2f}-{1e3 * max(ts['today']):.2f}), relres {res['today']:.1e}")
    print(f"  adjoint solve, H solve of a factor of P Z P^T (before)      {1e3 * t0:6.2f} ms "
          f"({1e3 * min(ts['before']):.2f}-{1e3 * max(ts['before']):.2f}), relres {res['before']:.1e}; "
          f"that factorisation {1e3 * t_second:.1f} ms")
    print(f"  ratio today/before per solve {t / t0:.2f}; solutions differ by "
          f"{np.linalg.norm(x - x0) / np.linalg.norm(x0):.1e}; the first adjoint solve costs {1e3 * t:.1f} ms "
          f"against {1e3 * (t_second + t0):.1f} ms (ratio {t / (t_second + t0):.3f})"
          + (f"; the second factor repays itself after {t_second / (t - t0):.0f} adjoint solves" if t > t0 else
             "; the second factor never repays itself"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mesh", default="96x32")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--far-field", choices=FAR_FIELDS, default=FlowParams().far_field)
    ap.add_argument("--adjoint", action="store_true", help="the adjoint solves of the shift-invert flow block")
    a = ap.parse_args()
    if a.adjoint:
        return adjoint(a.mesh, a.rounds, a.far_field)
    sec = SectionParams()
    fl = EulerFlow(sec, mach=0.10, mesh=a.mesh, far_field=a.far_field)
    S = CoupledSystem(sec, Transducer("plunge", 0.2, 1.0), fl, 7.0)
    A = (sp.identity(S.n, format="csc") - (2.0 * 0.2 / 3.0) * S.jacobian(S.equilibrium())).tocsc()
    metis, split = fl.coupled_factor.perm, fl.coupled_factor.split
    geometric = coupled_permutation(fl.flow_permutation("geometric"))
    whole = coupled_permutation(np.concatenate([flow_permutation(fl.ni, fl.ncj), np.arange(fl.nc, fl.n)]))
    makers = {"SuperLU, METIS order, plain solve (today's)": lambda: fl.coupled_factor(A)}
    if split is not None:
        makers["SuperLU, METIS order, plain solve, the whole matrix (before the split)"] = lambda: TunedLU(A, whole)
    makers |= {
        "SuperLU, METIS order, transposed solve": lambda: TunedFactory(metis, True, split)(A),
        "SuperLU, geometric order, plain solve": lambda: TunedFactory(geometric, None, split)(A),
        "SuperLU, geometric order, transposed solve (the solver of before)": lambda: TunedFactory(geometric, True,
                                                                                                 split)(A),
        "SuperLU, scipy's defaults": lambda: Default(A),
        "SuperLU, METIS order of the whole matrix, single precision": lambda: Single(A, whole),
    }
    if fl.wake is None:
        makers["block Thomas in the radial direction, dense blocks of two rings"] = lambda: RadialThomas(A, fl.ni,
                                                                                                        fl.ncj)
    else:
        print("block Thomas in the radial direction: not measured with the wake far field's states "
              "(--far-field freestream measures it)")
    try:
        import pypardiso  # noqa: F401

        makers["MKL PARDISO (pypardiso)"] = lambda: Pardiso(A)
    except ImportError:
        print("MKL PARDISO: pypardiso is not importable here (not a pinned requirement): not measured")
    try:
        import mumps  # noqa: F401

        makers["MUMPS (python-mumps)"] = lambda: Mumps(A)
    except ImportError:
        print("MUMPS: python-mumps is not importable here (not a pinned requirement): not measured")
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
