"""Benchmark of the Euler flow model hot paths on one mesh (default the paper mesh 96x32, M = 0.1).

Prints medians (min-max) over repeats of: the right-hand side (real, complex), the geometry of a
moving mesh, the coloured complex-step flow Jacobian with its far-field terms, the motion columns,
the factorisation and one solve of the BDF2 matrix I - (2/3) dt J of the coupled system with the
tuned sparse LU (against the geometric order of before and, for a far field with a part of rank one,
the whole matrix, interleaved) and with scipy's default splu (ratios printed), the complex shifted
factorisation, and one BDF2 step of the coupled model at dt = 0.2 (march_bdf2 with
factor=flow.coupled_factor, continuing from rest).

Then the eigen-analysis (euler_flow.spectrum, flutter): one spectrum at U* = 7 (plunge, chi 0.2, r 1) about the
three uncoupled structural frequencies, bordered on the U*-independent flow factorisation, against
scipy's eigs(J, sigma) on the assembled coupled matrix (its default LU) in the same run; one
baseline flutter boundary by the scan and by the Hopf point (with flutter-table cells continued in
r), the scan against the same search with the coupled matrix J(U*) - sigma I refactorised for every
U* (the unexploited full rebuild); with --march, the 3000-tau limit-cycle march (U* = 7, plunge,
chi 0.2, r 1, beta 100, dt 0.2) with its measured cycle (and with --march-baseline the same march
keeping only the factor in use, with --march-before the same march with the geometric ordering of
before, with plain and with transposed solves, with --march-whole the same march factorising the
whole matrix (the wake last; the factor before the part of rank one was split off), each in the
same process, with the ratio and the cycle's difference).  With --map-stability: the power map's
stability stage at power-map cells, the cell's flutter boundary (today's path, the Hopf solver
keeping its centres across the cells) against the Arnoldi mode table at U* 7 (the path before), in
the same process, with whether they agree on the cell's stability.

  .venv/bin/python benchmarks/euler.py [--mesh 96x32] [--mach 0.1] [--far-field F] [--repeat 5]
                                      [--march [--march-baseline] [--march-before] [--march-whole]]
                                      [--no-eigen] [--no-kernels] [--map-stability]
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
from aero_struct.integrate import SparseFactor, march_bdf2
from euler_flow import EulerFlow
from euler_flow.linsolve import TunedFactory, TunedLU, coupled_permutation, flow_permutation
from euler_flow.params import FAR_FIELDS, FlowParams


def interleaved(fns, repeat):
    """(median, min, max, last result) of each of fns, called in turn repeat times, so that compared
    tasks see the same machine (measured one after the other, the factorisation measured first read
    1.2 to 1.3 times slower on 96x32 than interleaved)."""
    ts, outs = [[] for _ in fns], [None] * len(fns)
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0 = time.perf_counter()
            outs[k] = fn()
            ts[k].append(time.perf_counter() - t0)
    return [(statistics.median(t), min(t), max(t), out) for t, out in zip(ts, outs)]


def timeit(fn, repeat):
    return interleaved([fn], repeat)[0]


def show(name, t):
    med, lo, hi = t[:3]
    print(f"{name:<46s} {med * 1e3:10.2f} ms  ({lo * 1e3:.2f}-{hi * 1e3:.2f})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mesh", default="96x32")
    ap.add_argument("--mach", type=float, default=0.10)
    ap.add_argument("--far-field", choices=FAR_FIELDS, default=FlowParams().far_field,
                    help="reference state of the far-field condition (euler_flow/farfield.py)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--march", action="store_true", help="also the 3000-tau limit-cycle march (minutes)")
    ap.add_argument("--march-baseline", action="store_true",
                    help="with --march: the same march keeping only the factor in use (6 more minutes)")
    ap.add_argument("--march-before", action="store_true",
                    help="with --march: the same march with the geometric ordering, plainly and with the transposed "
                         "solves of before (6 more minutes)")
    ap.add_argument("--march-whole", action="store_true",
                    help="with --march and the wake or vortex far field: the same march factorising the whole matrix "
                         "(the wake last; the factor before the split of its part of rank one; 2 to 3 more minutes)")
    ap.add_argument("--no-eigen", action="store_true", help="skip the spectrum and flutter benchmarks")
    ap.add_argument("--no-kernels", action="store_true", help="skip the kernel, LU and step benchmarks")
    ap.add_argument("--map-stability", action="store_true",
                    help="the power map's stability stage: flutter boundary against the Arnoldi mode table (minutes)")
    a = ap.parse_args()
    sec = SectionParams()
    t0 = time.perf_counter()
    fl = EulerFlow(sec, mesh=a.mesh, flow=FlowParams(mach=a.mach, far_field=a.far_field))
    print(f"mesh {a.mesh} ({fl.mesh.n_cells} cells, coupled n = {fl.n + 7}), M = {a.mach}: "
          f"model ready in {time.perf_counter() - t0:.2f} s "
          f"({'cache' if fl.from_cache else f'steady state, {fl.steady_iterations} PTC iterations'})")
    rep = a.repeat
    if not a.no_kernels:
        kernels(fl, sec, a, rep)
    if not a.no_eigen:
        eigen_benchmarks(fl, sec)
    if a.march:
        march_benchmark(fl, sec, a.march_baseline, a.march_before, a.march_whole)
    if a.map_stability:
        map_stability_benchmark(fl, sec)


#: power-map cells (mount, chi, r): both ends of the grid on each mounting, a stable pitch cell
MAP_CELLS = (("plunge", 0.05, 0.1), ("plunge", 1.0, 1.78), ("pitch", 0.2, 1.0), ("pitch", 1.0, 0.562),
             ("pitch", 0.75, 10.0), ("flap", 0.3, 1.0), ("flap", 1.0, 100.0))


def map_stability_benchmark(fl, sec, ustar: float = 7.0):
    from euler_flow.modes import mode_table

    print(f"power-map stability at U* {ustar:g}: the cell's flutter boundary (Hopf point and its check) against "
          "the Arnoldi mode table (analysis/powermap.py)")
    print(f"  {'cell':<22s} {'boundary':>9s} {'U*_F':>8s} {'table':>8s} {'max Re':>10s}  agree")
    ea = fl.eigen_analysis()
    t_b, t_t = [], []
    for mount, chi, r in MAP_CELLS:
        tr = Transducer(mount, chi, r)
        t0 = time.perf_counter()
        res = ea.flutter_boundary(sec, tr, ustar / 2, 2 * ustar, ea.scan[2])
        t_b.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        worst = max(m.eigenvalue.real for m in mode_table(CoupledSystem(sec, tr, fl, ustar)))
        t_t.append(time.perf_counter() - t0)
        unstable = res.ustar_f is not None and res.ustar_f < ustar
        print(f"  {mount} {chi:4.2f} {r:7.3f}      {t_b[-1]:8.2f}s {res.ustar_f or float('nan'):8.4f} "
              f"{t_t[-1]:7.2f}s {worst:+10.5f}  {'yes' if unstable == (worst > 0) else 'NO'}")
    print(f"  mean: boundary {statistics.mean(t_b):.2f} s, mode table {statistics.mean(t_t):.2f} s a cell "
          f"(ratio {statistics.mean(t_t) / statistics.mean(t_b):.1f})")


def kernels(fl, sec, a, rep):
    q, qd = np.array([0.01, 0.02, 0.01]), np.array([0.001, 0.002, 0.01])
    g = fl.mm.geometry(q, qd)
    w = fl.w_s
    wc = w + 1e-30j * np.random.default_rng(0).standard_normal(w.size)
    fl.geometry(q, qd)  # memoised: the right-hand side below reuses it
    show("rhs (residual, far field), real", timeit(lambda: fl.rhs(w, q, qd), 20 * rep))
    show("rhs (residual, far field), complex", timeit(lambda: fl.rhs(wc, q, qd), 20 * rep))
    show("geometry of the moving mesh", timeit(lambda: fl.mm.geometry(q, qd), 10 * rep))
    show("flow Jacobian (68 complex-step seeds, far field)", timeit(lambda: fl._flow_block(
        fl.cj.compressed(w[: fl.nc], g, fl.flow, fl._reference(w, g)), w, g), rep))
    show("motion columns R_q, R_qd, f_q (6 complex meshes)", timeit(lambda: fl._motion_columns(w, q, qd), rep))
    S = CoupledSystem(sec, Transducer("plunge", 0.2, 1.0), fl, 7.0)
    x0 = S.equilibrium()
    J = S.jacobian(x0)
    dt = 0.2
    A = (sp.identity(S.n, format="csc") - (2.0 * dt / 3.0) * J).tocsc()
    show("coupled Jacobian assembly (cached blocks)", timeit(lambda: S.jacobian(x0), rep))
    perm, split = fl.coupled_factor.perm, fl.coupled_factor.split
    # today's, the geometric order of before and (split far fields) the whole matrix, interleaved
    factors = [lambda: fl.coupled_factor(A), lambda: TunedFactory(geometric_permutation(fl), None, split)(A)]
    if split is not None:  # the matrix factorised whole, the wake last (before SplitLU)
        factors.append(lambda: TunedLU(A, whole_permutation(fl)))
    tt, tg, *tw = interleaved(factors, rep)
    show("factor BDF2 matrix, tuned (ND + NATURAL, 0.001)", tt)
    td = timeit(lambda: SparseFactor(A), max(2, rep // 2))
    show("factor BDF2 matrix, scipy default splu", td)
    b = np.random.default_rng(1).standard_normal(S.n)
    transposed = TunedFactory(perm, True, split)(A)  # the factor of the transpose, trans T
    solvers = [tt[3], transposed, tg[3]] + [t[3] for t in tw]
    st, sp_, sg, *sw = interleaved([lambda lu=lu: lu.solve(b) for lu in solvers], 10 * rep)
    sd = timeit(lambda: td[3].solve(b), 10 * rep)
    show("solve, tuned (METIS order, plain solve of P A P^T's factor)", st)
    show("solve, tuned order, transposed factor (trans T)", sp_)
    show("factor, geometric nested dissection", tg)
    show("solve, geometric nested dissection", sg)
    if split is not None:
        tw, sw = tw[0], sw[0]
        show("factor, the whole matrix (before the split)", tw)
        show("solve, the whole matrix (before the split)", sw)
        print(f"ratio today (the part of rank one split off)/before: factor {tt[0] / tw[0]:.2f}x, solve "
              f"{st[0] / sw[0]:.2f}x, nnz(L+U) {tt[3].nnz / 1e6:.2f} M against {tw[3].nnz / 1e6:.2f} M")
    show("solve, scipy default", sd)
    print(f"ratio transposed/plain solve: {sp_[0] / st[0]:.2f}x; geometric/METIS order: factor {tg[0] / tt[0]:.2f}x, "
          f"solve {sg[0] / st[0]:.2f}x, nnz(L+U) {tg[3].nnz / 1e6:.2f} M against {tt[3].nnz / 1e6:.2f} M")
    print(f"tuned LU: nnz(L+U) = {tt[3].nnz / 1e6:.2f} M, relres {tt[3].relres:.1e}, fallback {tt[3].fallback}; "
          f"default: {(td[3]._lu.L.nnz + td[3]._lu.U.nnz) / 1e6:.2f} M")
    print(f"ratio default/tuned: factor {td[0] / tt[0]:.2f}x, solve {sd[0] / st[0]:.2f}x")
    Ac = (J - 0.08j * sp.identity(S.n, format="csc")).tocsc()
    tc = timeit(lambda: fl.coupled_factor(Ac), max(2, rep // 2))
    show("factor J - 0.08i I (complex), tuned", tc)
    show("complex solve, tuned", timeit(lambda: tc[3].solve(b.astype(complex)), 5 * rep))
    x1 = S.initial_state()
    r = march_bdf2(S.F, S.jacobian, x1, dt, 2, x_prev=x1, factor=fl.coupled_factor)
    xs, xp = r.x, r.x_prev

    def one_step():
        return march_bdf2(S.F, S.jacobian, xs, dt, 1, x_prev=xp, factor=fl.coupled_factor)

    # the first call includes the one factorisation of a march (held by the Newton object of that call)
    t1 = timeit(one_step, rep)
    show("one BDF2 step incl. its Jacobian + factorisation", t1)
    print(f"  Newton iterations of the step: {t1[3].stats['newton_iterations']}")
    # the steady-state cost of a march: Newton iterations on a held factorisation
    F = S.F
    lu = fl.coupled_factor((sp.identity(S.n, format="csc") - (2 * dt / 3) * S.jacobian(xs)).tocsc())
    guess, rhs = 2 * xs - xp, (4 * xs - xp) / 3

    def held_step():
        y = guess.copy()
        for _ in range(2):
            y -= lu.solve(y - (2 * dt / 3) * F(y) - rhs)
        return y

    show("one BDF2 step, 2 Newton iterations on a held LU", timeit(held_step, 5 * rep))


def eigen_benchmarks(fl, sec):
    from aero_struct.stability import flutter_boundary as generic_boundary
    from aero_struct.stability import leading_oscillatory
    from euler_flow.flutter import coalescence_shift, flutter_boundary
    from euler_flow.spectrum import FlowEigen

    S = CoupledSystem(sec, Transducer("plunge", 0.2, 1.0), fl, 7.0)
    k = 6
    fe = FlowEigen(fl, k=k, ncv=30, tol=1e-10)
    shifts = fe.default_shifts(S)
    t0 = time.perf_counter()
    spec = fe.spectrum(S, shifts)
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    spec2 = fe.spectrum(CoupledSystem(sec, Transducer("plunge", 0.2, 1.0), fl, 7.1), shifts)
    t_reuse = time.perf_counter() - t0
    print(f"spectrum, {len(shifts)} shifts x k = {k}, bordered (incl. {len(shifts)} flow factorisations): "
          f"{t_first:8.2f} s, "
          f"{spec.solves} solves; at another U* reusing them: {t_reuse:.2f} s, {spec2.solves} solves")
    J = S.jacobian(S.equilibrium()).tocsc().astype(complex)
    t0 = time.perf_counter()
    ref = np.concatenate([spla.eigs(J, k=k, sigma=s, ncv=30, tol=1e-10, return_eigenvectors=False,
                                    v0=np.ones(S.n, complex)) for s in shifts])
    t_scipy = time.perf_counter() - t0
    err = max(np.min(np.abs(spec.eigenvalues - z)) for z in ref)
    print(f"spectrum, scipy eigs(J, sigma) with its default LU, same shifts and k: {t_scipy:8.2f} s "
          f"(ratio {t_scipy / t_first:.2f}x first, {t_scipy / t_reuse:.2f}x reused); eigenvalues agree to {err:.1e}")
    print(f"  leading oscillatory at U* = 7: {leading_oscillatory(spec.eigenvalues):.6f}")

    tr = Transducer()
    t0 = time.perf_counter()
    res = flutter_boundary(fl, sec, tr, 5.5, 10.0, 0.5, 1e-6)
    t_fl = time.perf_counter() - t0
    print(f"flutter boundary (bordered, fixed shift, {res.spectra} spectra + check): {t_fl:8.2f} s: "
          f"U*_F = {res.ustar_f:.5f}, omega_F = {res.omega_f:.5f} {res.message}")
    t0 = time.perf_counter()
    flutter_boundary(fl, sec, tr, 5.5, 10.0, 0.5, 1e-6, verify=False)
    t_search = time.perf_counter() - t0
    print(f"  of which the search ({res.spectra} spectra): {t_search:8.2f} s, the check: {t_fl - t_search:.2f} s")
    hopf_benchmark(fl, sec, res, t_fl)
    sigma = coalescence_shift(CoupledSystem(sec, tr, fl, 5.5))

    def rebuild_spectrum(system):
        """The unexploited path: factor the coupled J(U*) - sigma I for every U* (tuned LU)."""
        J = system.jacobian(system.equilibrium()).astype(complex)
        A = (J - sigma * sp.identity(system.n, format="csc")).tocsc()
        lu = fl.coupled_factor(A)
        op = spla.LinearOperator(A.shape, matvec=lu.solve, dtype=complex)
        return spla.eigs(spla.LinearOperator(A.shape, matvec=lambda x: x, dtype=complex), k=4, sigma=sigma, OPinv=op,
                         ncv=20, tol=1e-10, v0=np.ones(system.n, complex), return_eigenvectors=False)

    t0 = time.perf_counter()
    res2 = generic_boundary(lambda u: CoupledSystem(sec, tr, fl, u), 5.5, 10.0, 0.5, 1e-6, spectrum=rebuild_spectrum)
    t_rb = time.perf_counter() - t0
    print(f"flutter boundary, coupled matrix refactorised per U* ({res2.spectra} spectra, no check): {t_rb:8.2f} s "
          f"(ratio {t_rb / t_search:.2f}x the bordered search): U*_F = {res2.ustar_f:.5f}")


def hopf_benchmark(fl, sec, scan, t_scan):
    """The Hopf-point solve (euler_flow.hopf) of the same boundary against the scan above, then
    flutter-table cells in r (plunge, chi 0.2, r 1 -> 1.2 -> 1.5) continued one from the next."""
    from euler_flow.hopf import HopfSolver, hopf_boundary

    tr = Transducer()
    t0 = time.perf_counter()
    res, point = hopf_boundary(fl, sec, tr, 5.5, 10.0)
    t_h = time.perf_counter() - t0
    s = res.search
    print(f"flutter boundary, Hopf point from the strip-theory start ({s['newton_iterations']} Newton iterations, "
          f"{s['factorisations']} factorisations, {s['solves']} solves, check included): {t_h:8.2f} s "
          f"(ratio scan/Hopf {t_scan / t_h:.2f}x): U*_F = {res.ustar_f:.8f} ({res.ustar_f - scan.ustar_f:+.1e} "
          f"against the scan), omega_F = {res.omega_f:.8f}, residual {s['residual']:.1e}")
    t0 = time.perf_counter()
    hopf_boundary(fl, sec, tr, 5.5, 10.0, verify=False)
    t_n = time.perf_counter() - t0
    print(f"  of which Newton with its factorisation and series: {t_n:8.2f} s, the check: {t_h - t_n:.2f} s")
    hs = HopfSolver(fl)
    prev = None
    for r in (1.0, 1.2, 1.5):
        t0 = time.perf_counter()
        cell, prev = hopf_boundary(fl, sec, Transducer("plunge", 0.2, r), 5.5, 10.0, solver=hs, start=prev)
        s = cell.search
        print(f"  table cell plunge chi 0.2 r {r:g} ({'continued from r before' if r > 1.0 else 'strip-theory start'}, "
              f"{s['factorisations']} factorisations, {s['solves']} solves, check included): "
              f"{time.perf_counter() - t0:6.2f} s: U*_F = {cell.ustar_f:.6f}")


def geometric_permutation(fl):
    """The coupled unknowns' order with the geometric nested dissection of before."""
    return coupled_permutation(fl.flow_permutation("geometric"))


def whole_permutation(fl):
    """The coupled unknowns' order of the whole matrix, METIS's cells then the wake's states (the
    tuned LU's before the part of rank one was split off: linsolve.SplitLU)."""
    return coupled_permutation(np.concatenate([flow_permutation(fl.ni, fl.ncj), np.arange(fl.nc, fl.n)]))


def march_benchmark(fl, sec, baseline: bool, before: bool, whole: bool):
    from aero_struct.cycles import measure_cycle
    from euler_flow.march import march

    tr = Transducer("plunge", 0.2, 1.0)
    S = CoupledSystem(sec, tr, fl, 7.0)
    runs = [("factor library (default)", 16, None)]
    if baseline:
        runs.append(("baseline: only the factor in use", 1, None))
    if before:
        runs.append(("baseline: the geometric nested dissection, plain solves", 16,
                     TunedFactory(geometric_permutation(fl), None, fl.coupled_factor.split)))
        runs.append(("baseline: the geometric nested dissection, transposed solves (the solver of before)", 16,
                     TunedFactory(geometric_permutation(fl), True, fl.coupled_factor.split)))
    if whole and fl.coupled_factor.split is not None:
        runs.append(("baseline: the whole matrix (before the split)", 16,
                     TunedFactory(whole_permutation(fl))))
    walls, cycles = [], []
    for name, keep, factor in runs:
        print(f"march 3000 tau, {name}:")
        res = march(S, 0.2, 15000, window=1000, keep_factors=keep, factor=factor,
                    progress=lambda p: print(f"  window {p.window:3d}  tau {p.tau:7.1f}  "
                                             f"Newton {p.newton_iterations:5d}  "
                                             f"factorisations {p.factorisations:3d}  residual {p.residual:.2e}  "
                                             f"{p.wall_s:7.1f} s", flush=True))
        y = res.y
        m = measure_cycle(res.t, y[:, 1], y[:, 0], y[:, 2], y[:, 6], tr.power(y[:, 6]), 1000.0, tr.common_factor(sec))
        st = res.stats
        walls.append(st["wall_s"])
        print(f"march 3000 tau ({st['steps']} steps): {st['wall_s']:.1f} s, "
              f"{st['newton_iterations'] / st['steps']:.2f} "
              f"Newton iterations per step, {st['factorisations']} factorisations, {st['factors_kept']} kept")
        print(f"  cycle: alpha {m.alpha:.5f}  xi {m.xi:.5f}  v {m.v:.5f}  power {m.power:.4e}  "
              f"period {m.period:.3f}  {m.status}")
        cycles.append(np.array([m.alpha, m.xi, m.v, m.power]))
    for (name, _, _), wall, cyc in zip(runs[1:], walls[1:], cycles[1:]):
        diff = np.abs(cyc / cycles[0] - 1.0).max()
        print(f"ratio {name} / default: {wall / walls[0]:.2f}x; cycle (alpha, xi, v, power) equal to {diff:.1e}")


if __name__ == "__main__":
    main()
