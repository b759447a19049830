"""Benchmark of the Euler flow model hot paths on one mesh (default the paper mesh 96x32, M = 0.1).

Prints medians (min-max) over repeats of: one residual (real, complex), the geometry of a moving
mesh, the coloured complex-step flow Jacobian, the motion columns, the factorisation and one solve
of the BDF2 matrix I - (2/3) dt J of the coupled system with the tuned sparse LU and with scipy's
default splu (ratio printed), the complex shifted factorisation, and one BDF2 step of the coupled
model at dt = 0.2 (march_bdf2 with factor=flow.factor, continuing from rest).

  .venv/bin/python benchmarks/euler.py [--mesh 96x32] [--mach 0.1] [--repeat 5]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from aero_struct import CoupledSystem, SectionParams, Transducer
from aero_struct.integrate import SparseFactor, march_bdf2
from euler_flow import EulerFlow
from euler_flow.residual import residual


def timeit(fn, repeat):
    ts = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts), max(ts), out


def show(name, t):
    med, lo, hi = t[:3]
    print(f"{name:<46s} {med * 1e3:10.2f} ms  ({lo * 1e3:.2f}-{hi * 1e3:.2f})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mesh", default="96x32")
    ap.add_argument("--mach", type=float, default=0.10)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    sec = SectionParams()
    t0 = time.perf_counter()
    fl = EulerFlow(sec, mach=a.mach, mesh=a.mesh)
    print(f"mesh {a.mesh} ({fl.mesh.n_cells} cells, coupled n = {fl.n + 7}), M = {a.mach}: "
          f"model ready in {time.perf_counter() - t0:.2f} s ({'cache' if fl.from_cache else f'steady state, {fl.steady_iterations} PTC iterations'})")
    rep = a.repeat
    q, qd = np.array([0.01, 0.02, 0.01]), np.array([0.001, 0.002, 0.01])
    g = fl.mm.geometry(q, qd)
    w = fl.w_s
    wc = w + 1e-30j * np.random.default_rng(0).standard_normal(w.size)
    show("residual, real", timeit(lambda: residual(w, g, fl.flow), 20 * rep))
    show("residual, complex", timeit(lambda: residual(wc, g, fl.flow), 20 * rep))
    show("geometry of the moving mesh", timeit(lambda: fl.mm.geometry(q, qd), 10 * rep))
    show("flow Jacobian (64 complex-step seeds + CSR)", timeit(lambda: fl.cj.flow_jacobian(w, g, fl.flow), rep))
    show("motion columns R_q, R_qd, f_q (6 complex meshes)", timeit(lambda: fl._motion_columns(w, q, qd), rep))
    S = CoupledSystem(sec, Transducer("plunge", 0.2, 1.0), fl, 7.0)
    x0 = S.equilibrium()
    J = S.jacobian(x0)
    dt = 0.2
    A = (sp.identity(S.n, format="csc") - (2.0 * dt / 3.0) * J).tocsc()
    show("coupled Jacobian assembly (cached blocks)", timeit(lambda: S.jacobian(x0), rep))
    tt = timeit(lambda: fl.factor(A), rep)
    show("factor BDF2 matrix, tuned (ND + NATURAL, 0.001)", tt)
    td = timeit(lambda: SparseFactor(A), max(2, rep // 2))
    show("factor BDF2 matrix, scipy default splu", td)
    b = np.random.default_rng(1).standard_normal(S.n)
    st = timeit(lambda: tt[3].solve(b), 10 * rep)
    sd = timeit(lambda: td[3].solve(b), 10 * rep)
    show("solve, tuned", st)
    show("solve, scipy default", sd)
    print(f"tuned LU: nnz(L+U) = {tt[3].nnz / 1e6:.2f} M, relres {tt[3].relres:.1e}, fallback {tt[3].fallback}; "
          f"default: {(td[3]._lu.L.nnz + td[3]._lu.U.nnz) / 1e6:.2f} M")
    print(f"ratio default/tuned: factor {td[0] / tt[0]:.2f}x, solve {sd[0] / st[0]:.2f}x")
    Ac = (J - 0.08j * sp.identity(S.n, format="csc")).tocsc()
    tc = timeit(lambda: fl.factor(Ac), max(2, rep // 2))
    show("factor J - 0.08i I (complex), tuned", tc)
    show("complex solve, tuned", timeit(lambda: tc[3].solve(b.astype(complex)), 5 * rep))
    x1 = S.initial_state()
    r = march_bdf2(S.F, S.jacobian, x1, dt, 2, x_prev=x1, factor=fl.factor)
    xs, xp = r.x, r.x_prev

    def one_step():
        return march_bdf2(S.F, S.jacobian, xs, dt, 1, x_prev=xp, factor=fl.factor)

    # the first call includes the one factorisation of a march (held by the Newton object of that call)
    t1 = timeit(one_step, rep)
    show("one BDF2 step incl. its Jacobian + factorisation", t1)
    print(f"  Newton iterations of the step: {t1[3].stats['newton_iterations']}")
    # the steady-state cost of a march: Newton iterations on a held factorisation
    F = S.F
    lu = fl.factor((sp.identity(S.n, format="csc") - (2 * dt / 3) * S.jacobian(xs)).tocsc())
    guess, rhs = 2 * xs - xp, (4 * xs - xp) / 3

    def held_step():
        y = guess.copy()
        for _ in range(2):
            y -= lu.solve(y - (2 * dt / 3) * F(y) - rhs)
        return y

    show("one BDF2 step, 2 Newton iterations on a held LU", timeit(held_step, 5 * rep))


if __name__ == "__main__":
    main()
