"""Strip-theory timings: one flutter boundary, one 3000-tau march with each scheme.

Each timing is the median of several repeats, printed with its ratio to a baseline run in the
same process: the flutter search against the same scan refined by scipy's brentq, the marches
against scipy's solve_ivp (BDF, rtol 1e-8, analytic Jacobian) over the same 3000 tau, and the same
marches compiled (harvester_rom.compiled, what analysis.runs.run_lco uses) against them.
Budgets (docs/benchmarks.md): flutter boundary < 50 ms, 3000-tau BDF2 march < 2 s.

    .venv/bin/python benchmarks/strip.py [--repeats N]
"""
import aero_struct  # noqa: F401  # isort: skip  (before numpy: one BLAS thread, aero_struct/__init__.py)
import argparse

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from timing import strip_case, timed

from aero_struct.integrate import march_bdf2, march_heun
from aero_struct.stability import flutter_boundary, leading_oscillatory
from harvester_rom import compiled


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    n = ap.parse_args().repeats
    sec, tr, aero, at = strip_case()

    t_ours, res = timed(lambda: flutter_boundary(at), n)

    def brent():
        g = lambda u: leading_oscillatory(np.linalg.eigvals(at(u).A)).real  # noqa: E731
        grid = np.arange(3.0, 12.0 + 1e-9, 0.1)
        vals = [g(u) for u in grid]
        k = next(i for i, v in enumerate(vals) if v > 0)
        return brentq(g, grid[k - 1], grid[k], xtol=1e-10)

    t_base, u_b = timed(brent, n)
    print(f"flutter boundary (plunge, chi 0.2, r 1): {1e3 * t_ours:.1f} ms, U*_F = {res.ustar_f:.10f}, "
          f"{res.spectra} spectra | scan + brentq {1e3 * t_base:.1f} ms (U*_F = {u_b:.10f}) | "
          f"ratio {t_ours / t_base:.2f} | budget 50 ms")

    s = at(7.0)
    x0 = s.initial_state()
    t_bdf, r = timed(lambda: march_bdf2(s.F, s.jacobian, x0, 0.2, 15000), max(1, n // 2))
    t_heun, _ = timed(lambda: march_heun(s.F, x0, 0.05, 60000), max(1, n // 2))
    t_ivp, _ = timed(lambda: solve_ivp(lambda t, x: s.F(x), (0, 3000), x0, method="BDF", rtol=1e-8, atol=1e-11,
                                       jac=lambda t, x: s.jacobian(x)), 1)
    print(f"3000-tau march, U* = 7: BDF2 dt 0.2 {t_bdf:.3f} s ({r.stats['newton_iterations']} Newton iterations, "
          f"{r.stats['factorisations']} factorisations) | Heun dt 0.05 {t_heun:.3f} s | "
          f"solve_ivp BDF {t_ivp:.3f} s | ratios BDF2/ivp {t_bdf / t_ivp:.2f}, Heun/ivp {t_heun / t_ivp:.2f} | "
          f"budget 2 s")

    # what analysis.runs.run_lco marches strip theory with: the same steps, compiled (harvester_rom.compiled)
    G, Q = s.polynomial()
    compiled.march_bdf2(G, Q, x0, 0.2, 10)  # compiled, or loaded from numba's cache, before the timing
    t_cb, rc = timed(lambda: compiled.march_bdf2(G, Q, x0, 0.2, 15000), n)
    t_ch, rh = timed(lambda: compiled.march_heun(G, Q, x0, 0.05, 60000), n)
    h = march_heun(s.F, x0, 0.05, 60000)
    print(f"the same marches compiled (run_lco's): BDF2 {1e3 * t_cb:.1f} ms ({rc.stats['newton_iterations']} Newton "
          f"iterations; states within {np.abs(rc.y - r.y).max():.1e} of the march above) | Heun {1e3 * t_ch:.1f} ms "
          f"(within {np.abs(rh.y - h.y).max():.1e}) | ratios to the marches above {t_cb / t_bdf:.3f}, "
          f"{t_ch / t_heun:.3f}")


if __name__ == "__main__":
    main()
