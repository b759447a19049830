"""The strip-theory study at the paper's construction point (the demo's main job):
the flutter boundary for each mounting and the plunge-mounted limit cycle."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from aero_struct import MOUNTS, SectionParams, StripTheory, Transducer
from aero_struct.checks import check_ustar

from . import __version__
from .plots import plot_response
from .runs import flutter, run_lco, system_factory


def strip_study(ustar: float, chi: float, r: float, out: Path) -> int:
    ustar = check_ustar(ustar)
    section = SectionParams()
    aero = StripTheory(section)
    wall0 = time.perf_counter()
    print(f"strip theory, chi = {chi:g}, r = {r:g}: flutter boundary by mounting")
    print(f"  {'mounting':<9s} {'U*_F':>10s} {'omega_F':>9s} {'shift [%]':>10s}")
    rows = []
    base = None
    for mount in MOUNTS:
        res = flutter(aero, section, Transducer(mount, chi, r))
        if mount == "none":
            base = res.ustar_f
        shift = 100.0 * (res.ustar_f / base - 1.0) if res.ustar_f is not None else float("nan")
        rows.append({"mount": mount, "ustar_f": res.ustar_f, "omega_f": res.omega_f, "shift_percent": shift})
        print(f"  {mount:<9s} {res.ustar_f:10.4f} {res.omega_f:9.4f} {shift:+10.2f}")

    transducer = Transducer("plunge", chi, r)
    system = system_factory(aero, section, transducer)(ustar)
    run = run_lco(system)
    m = run.measure
    print(f"\nplunge-mounted limit cycle at U* = {ustar:g} (BDF2 dt 0.2, 3000 tau, last 1000): {m.status}, "
          f"{m.cycles} cycles")
    for name, val in (("alpha [rad]", m.alpha), ("xi", m.xi), ("delta [rad]", m.delta), ("v", m.v),
                      ("<p> own reference", m.power), ("<p> common reference", m.power_common),
                      ("period", m.period), ("xi/alpha ratio", m.ratio_xi_alpha),
                      ("phase xi on alpha [deg]", m.phase_xi_alpha_deg),
                      ("max |alpha| in the record", m.alpha_max_record)):
        print(f"  {name:<26s} {val:.6g}")
    out.mkdir(parents=True, exist_ok=True)
    png = plot_response(run.t, run.q[:, 1], run.q[:, 0], run.v, out / "strip_response.png",
                        f"strip theory, U* = {ustar:g}, plunge mounting, chi {chi:g}, r {r:g} "
                        f"(shaded: measured cycles)", (m.t_start, m.t_end))
    summary = {"version": __version__, "ustar": ustar, "chi": chi, "r": r, "flutter": rows, "lco": m.as_dict()}
    (out / "strip_study.json").write_text(json.dumps(summary, indent=2))
    print(f"\nwrote {png} and {out / 'strip_study.json'} ({time.perf_counter() - wall0:.1f} s)", file=sys.stderr)
    return 0
