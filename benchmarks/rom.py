"""Reduced-model timings on strip theory (plunge, chi 0.2, r 1.0, U* = 7.0, basis paper at 7.0):
the ROM build and a 3000-tau reduced march with each scheme, as medians of repeats, against two
baselines in the same process: the reduced model marched by the generic steppers of
aero_struct.integrate on its numpy right-hand side (the path before harvester_rom.compiled, with
the ratio and the largest difference of the states), and the full model's march with the same
scheme and step; then the reduced cycle of each against Heun at dt 0.05 (the ROM has no stiff
states: Heun at dt 0.2 is stable and accurate on it, unlike on the full model).  The first
compiled march of the process (numba's cache loaded, or the kernels compiled) is timed apart.
With --euler, the same on the flow model: the build (eigen-analysis and tensors) and the reduced
march against the full model's march.  Budgets (docs/benchmarks.md): ROM march over 3000 tau
<= 0.1 s, build on 96x32 <= 30 s.

    .venv/bin/python benchmarks/rom.py [--repeats N] [--euler [NIxNJ]] [--cells [NIxNJ]]

--cells: the flow model's reduced model at power-map cells, continued modes against a fresh
Arnoldi eigen-analysis per cell (goal <= 2 s a cell on 96x32).
"""
import aero_struct  # noqa: F401  # isort: skip  (before numpy: one BLAS thread, aero_struct/__init__.py)
import argparse
import time

import numpy as np
from timing import strip_case, timed

from aero_struct.cycles import measure_cycle
from aero_struct.integrate import march_bdf2, march_heun
from harvester_rom import build_rom

BUDGET_MARCH_S = 0.1
HEUN_DT_MAX_FULL = 0.05  # the full strip model's Heun step (its stiff lag states)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--euler", metavar="NIxNJ", nargs="?", const="96x32",
                    help="also the flow model (default mesh 96x32, M 0.1): build and reduced march (minutes)")
    ap.add_argument("--cells", metavar="NIxNJ", nargs="?", const="96x32",
                    help="the flow model's ROM at power-map cells: continued modes against a fresh Arnoldi solve")
    a = ap.parse_args()
    if a.cells:
        cells(a.cells)
        return
    strip(a.repeats)
    if a.euler:
        euler(a.euler)


#: power-map cells (mount, chi, r) at U* 7 over the paper's grid, its anchors among them
CELLS = tuple(("plunge", c, r) for c in (1.0, 0.5, 0.05) for r in (10 ** -0.5, 10 ** 0.25, 10.0)) + tuple(
    ("pitch", c, r) for c in (1.0, 0.2) for r in (10 ** -0.25, 1.0, 10 ** 0.75))


def cells(mesh: str):
    """The reduced model (the default basis at U* 7: 'forced' on the default far field, as the power
    map's) at each of CELLS on one flow model: a fresh Arnoldi eigen-analysis per cell (FlowEigen
    about the plunge and pitch frequencies, two factorisations), against the eigenpairs continued
    from the baseline's (euler_flow.continuation: the reference and its centres made once, at the
    first cell), with the retained eigenvalues' difference and the 3000-tau cycle of each.  A cell
    whose basis is refused (harvester_rom.selection) is timed to the refusal and said so."""
    from aero_struct import CoupledSystem, SectionParams, Transducer
    from euler_flow import EulerFlow
    from euler_flow.modes import TABLE_EIGEN
    from euler_flow.spectrum import FlowEigen
    from harvester_rom.selection import ModeSelectionError

    sec = SectionParams()
    flow = EulerFlow(sec, mach=0.10, mesh=mesh)
    print(f"euler {mesh}: the reduced model at {len(CELLS)} power-map cells, U* 7, default basis")
    print(f"  {'cell':<22s} {'Arnoldi':>8s} {'continued':>9s}  method        |d lambda|  alpha (Arnoldi, rel. diff)")
    t_a, t_c = [], []

    def build(at, **kw):
        try:
            return build_rom(at, 7.0, **kw)
        except ModeSelectionError as err:
            return err

    for mount, chi, r in CELLS:
        at = lambda u, tr=Transducer(mount, chi, r): CoupledSystem(sec, tr, flow, u)  # noqa: E731
        arnoldi = FlowEigen(flow, **TABLE_EIGEN).eigensolver(freedoms=("plunge", "pitch"))
        ta, ra = timed(lambda: build(at, eigensolver=arnoldi), 1)
        tc, rc = timed(lambda: build(at), 1)
        t_a.append(ta)
        t_c.append(tc)
        if isinstance(ra, Exception) or isinstance(rc, Exception):
            why = "; ".join(f"{k} refused: {str(e).split(';')[0][:80]}" for k, e in (("Arnoldi", ra), ("continued", rc))
                            if isinstance(e, Exception))
            print(f"  {mount} {chi:4.2f} {r:7.3f}      {ta:7.2f}s {tc:8.2f}s  {why}")
            continue
        dl = max(abs(m.eigenvalue - n.eigenvalue) for (_, m), (_, n) in zip(ra.basis.modes, rc.basis.modes))
        alpha = [np.abs(rom.march(t_end=3000.0, dt=0.2, scheme="bdf2").q[-5000:, 1]).max() for rom in (ra, rc)]
        method = rc.build["eigen_method"].split(" ")[0]
        print(f"  {mount} {chi:4.2f} {r:7.3f}      {ta:7.2f}s {tc:8.2f}s  {method:<12s} {dl:10.1e}  "
              f"{alpha[0]:.6f} ({alpha[1] / alpha[0] - 1:+.1e})")
    rest = t_c[1:]
    print(f"  Arnoldi: {np.mean(t_a):.2f} s a cell; continued: the first cell (the reference and its centres) "
          f"{t_c[0]:.1f} s, the others {np.mean(rest):.2f} s mean, {np.median(rest):.2f} s median, "
          f"{max(rest):.2f} s most; ratio {np.mean(t_a) / np.mean(rest):.1f} (goal: <= 2 s a cell)")


def euler(mesh: str):
    """The flow model's ROM at U* 7 (plunge, chi 0.2, r 1, basis paper built at 7): the build with
    its eigen-analysis and tensors, the reduced 3000-tau march, against 100 steps of the full
    model's BDF2 march (dt 0.2) in the same process, scaled to 3000 tau."""
    from aero_struct import CoupledSystem, SectionParams, Transducer
    from euler_flow import EulerFlow
    from euler_flow.march import march

    sec, tr = SectionParams(), Transducer("plunge", 0.2, 1.0)
    flow = EulerFlow(sec, mach=0.10, mesh=mesh)
    at = lambda u: CoupledSystem(sec, tr, flow, u)  # noqa: E731
    t_build, rom = timed(lambda: build_rom(at, 7.0, "paper", 7.0), 1)
    b = rom.build
    print(f"euler {mesh}: ROM build {t_build:.1f} s (eigen-analysis {b['eigen_s']:.1f} s, "
          f"tensors {b['tensors_s']:.1f} s, "
          f"{b['evaluations']} residual evaluations)")
    s = rom.system
    t_full, _ = timed(lambda: march(s, 0.2, 100, window=100), 1)
    t_full *= 150.0
    for scheme in ("heun", "bdf2"):
        t_rom, _ = timed(lambda: rom.march(3000.0, 0.2, scheme), 3)
        ok = "within" if t_rom <= BUDGET_MARCH_S else "OVER"
        print(f"euler {mesh}: 3000-tau reduced march, {scheme} dt 0.2: {t_rom:.3f} s | full model's BDF2 march "
              f"(100 steps x 150) {t_full:.0f} s | ratio full/ROM {t_full / t_rom:.0f} | "
              f"budget {BUDGET_MARCH_S} s: {ok}")


def numpy_form(rom):
    """The reduced right-hand side and Jacobian as numpy expressions (the path before compiled.py):
    G [y; z^2; z^3] with z = Q y, and L + B_r y + (1/2) C_r y y."""
    G, Q, L, B_r, C_r = rom.G, rom.Q, rom.L, rom.B_r, rom.C_r

    def rhs(y, t=0.0):
        z = Q @ y
        z2 = z * z
        return G @ np.concatenate((y, z2, z2 * z))

    return rhs, (lambda y: L + B_r @ y + 0.5 * (C_r @ y) @ y)


def strip(n: int):
    sec, tr, aero, at = strip_case()

    t_build, rom = timed(lambda: build_rom(at, 7.0, "paper", 7.0), max(5, n))
    s = rom.system
    print(f"ROM build (dense eig of 15 states, selection, {rom.build['evaluations']} residual evaluations): "
          f"{1e3 * t_build:.1f} ms")
    t0 = time.perf_counter()
    rom.march(0.4, 0.2, "bdf2")
    rom.march(0.4, 0.2, "heun")
    print(f"first compiled marches of the process (numba's cache loaded or the kernels compiled): "
          f"{time.perf_counter() - t0:.3f} s")
    x0 = s.initial_state()
    y0 = rom.initial_coordinates()
    numpy_rhs, numpy_jac = numpy_form(rom)
    amplitudes = {}
    for scheme, dt in (("heun", 0.05), ("heun", 0.2), ("bdf2", 0.2)):
        steps = int(round(3000.0 / dt))
        t_rom, run = timed(lambda: rom.march(3000.0, dt, scheme), n)
        if scheme == "heun":
            t_old, old = timed(lambda: march_heun(numpy_rhs, y0, dt, steps), max(1, n // 2))
        else:
            t_old, old = timed(lambda: march_bdf2(numpy_rhs, numpy_jac, y0, dt, steps), max(1, n // 2))
        diff = np.abs(run.y - old.y).max() / np.abs(old.y).max()
        amplitudes[(scheme, dt)] = measure_cycle(run.t, run.q[:, 1], run.q[:, 0], run.q[:, 2], run.v, run.power,
                                                 1000.0, tr.common_factor(sec))
        if scheme == "heun" and dt > HEUN_DT_MAX_FULL:
            t_fom = None  # Heun is unstable on the full model's stiff states at this step
        elif scheme == "heun":
            t_fom, _ = timed(lambda: march_heun(s.F, x0, dt, steps), max(1, n // 2))
        else:
            t_fom, _ = timed(lambda: march_bdf2(s.F, s.jacobian, x0, dt, steps), max(1, n // 2))
        # the floor of the generic stepper: the same march of the linear part alone, y' = L y
        L = rom.L
        if scheme == "heun":
            t_floor, _ = timed(lambda: march_heun(lambda y, t: L @ y, y0, dt, steps), max(1, n // 2))
        else:
            t_floor, _ = timed(lambda: march_bdf2(lambda y, t: L @ y, lambda y: L, y0, dt, steps), max(1, n // 2))
        ok = "within" if t_rom <= BUDGET_MARCH_S else "OVER"
        full = "unstable at this step" if t_fom is None else f"{t_fom:.3f} s | ratio ROM/full {t_rom / t_fom:.3f}"
        print(f"3000-tau march, {scheme} dt {dt}: ROM (m = {rom.m}) compiled {t_rom:.4f} s | generic stepper, numpy "
              f"right-hand side {t_old:.3f} s (ratio {t_old / t_rom:.0f}, states differ by {diff:.1e} of the "
              f"largest) | its floor (y' = L y) {t_floor:.3f} s | full model (n = {s.n}) {full} | "
              f"budget {BUDGET_MARCH_S} s: {ok}")


    ref = amplitudes[("heun", 0.05)]
    for key, m in amplitudes.items():
        print(f"  ROM cycle, {key[0]} dt {key[1]}: alpha {m.alpha:.6f} ({m.alpha / ref.alpha - 1:+.1e}), "
              f"xi {m.xi:.6f} ({m.xi / ref.xi - 1:+.1e}), v {m.v:.6f} ({m.v / ref.v - 1:+.1e}) against heun dt 0.05")


if __name__ == "__main__":
    main()
