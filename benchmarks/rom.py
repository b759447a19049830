"""Reduced-model timings on strip theory (plunge, chi 0.2, r 1.0, U* = 7.0, basis paper at 7.0):
the ROM build and a 3000-tau reduced march with each scheme, each against the full model's march
with the same scheme and step in the same process (the baseline), as medians of repeats.
Budgets (DESIGN.md section 6, issue 5): ROM march over 3000 tau <= 0.5 s.

    .venv/bin/python benchmarks/rom.py [--repeats N]
"""
import aero_struct  # noqa: F401  before numpy: one BLAS thread (aero_struct/__init__.py)
import argparse

from aero_struct.integrate import march_bdf2, march_heun
from timing import strip_case, timed
from harvester_rom import build_rom

BUDGET_MARCH_S = 0.5


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    n = ap.parse_args().repeats
    sec, tr, aero, at = strip_case()

    t_build, rom = timed(lambda: build_rom(at, 7.0, "paper", 7.0), max(5, n))
    s = rom.system
    print(f"ROM build (dense eig of 15 states, selection, {rom.build['evaluations']} residual evaluations): "
          f"{1e3 * t_build:.1f} ms")
    x0 = s.initial_state()
    for scheme, dt in (("heun", 0.05), ("bdf2", 0.2)):
        steps = int(round(3000.0 / dt))
        t_rom, _ = timed(lambda: rom.march(3000.0, dt, scheme), n)
        if scheme == "heun":
            t_fom, _ = timed(lambda: march_heun(s.F, x0, dt, steps), max(1, n // 2))
        else:
            t_fom, _ = timed(lambda: march_bdf2(s.F, s.jacobian, x0, dt, steps), max(1, n // 2))
        # the floor of the shared stepper: the same march of the linear part alone, y' = L y
        L = rom.L
        y0 = rom.initial_coordinates()
        if scheme == "heun":
            t_floor, _ = timed(lambda: march_heun(lambda y, t: L @ y, y0, dt, steps), max(1, n // 2))
        else:
            t_floor, _ = timed(lambda: march_bdf2(lambda y, t: L @ y, lambda y: L, y0, dt, steps), max(1, n // 2))
        ok = "within" if t_rom <= BUDGET_MARCH_S else "OVER"
        print(f"3000-tau march, {scheme} dt {dt}: ROM (m = {rom.m}) {t_rom:.3f} s | full model (n = {s.n}) "
              f"{t_fom:.3f} s | ratio ROM/full {t_rom / t_fom:.2f} | stepper floor (y' = L y) {t_floor:.3f} s | "
              f"budget {BUDGET_MARCH_S} s: {ok}")


if __name__ == "__main__":
    main()
