"""The far-field radius study of the flow model (docs/euler_model.md, Far field).

  python -m analysis.farfield_study [--far-field wake|freestream|vortex] [--radii 20 40 80 160 320]
                                   [--mach 0.1] [--k4 0.015625] [--json FILE]

For each radius R the paper's 96x32 mesh is extended outward with the wall spacing held: first
cell height 0.0032 b, square outer cells, and four node rings added per doubling of R (96x28 at
20 b, 96x32 at 40 b, ..., 96x44 at 320 b).  On each it measures the steady lift slope
dC_L/dalpha at alpha = 0 and the flutter boundary (U*_F, omega_F) of the bare section (no
transducer), and extrapolates each to R -> infinity by Richardson in 1/R from the two largest radii.
`--k4` sets the JST fourth-difference coefficient (default 1/64), for the dissipation study at one
radius (`--radii 40 --k4 K`: the paper's mesh).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

from aero_struct import SectionParams, Transducer
from aero_struct.checks import InputError
from euler_flow.model import EulerFlow
from euler_flow.params import FAR_FIELDS, FlowParams

from .runs import flutter

#: the paper's mesh at the paper's radius, and the wall spacing the study holds
BASE_NJ, BASE_RADIUS, FIRST_HEIGHT = 32, 40.0, 0.0032


def mesh_label(radius: float) -> str:
    """96xNJ:radius=R:first=0.0032 with four rings per doubling of R from 96x32 at 40 b."""
    rings = 4.0 * math.log2(radius / BASE_RADIUS)
    if abs(rings - round(rings)) > 1e-9:
        raise InputError(f"the study's radii are 40 b times a power of 2 (four rings per doubling), got {radius:g}")
    return f"96x{BASE_NJ + round(rings)}:radius={radius:g}:first={FIRST_HEIGHT:g}"


def richardson(rows: list[dict], key: str) -> float:
    """Limit R -> infinity of rows[key] from the two largest radii, error assumed linear in 1/R."""
    a, b = sorted(rows, key=lambda r: r["radius"])[-2:]
    ha, hb = 1.0 / a["radius"], 1.0 / b["radius"]
    return (b[key] * ha - a[key] * hb) / (ha - hb)


def study(radii: list[float], mach: float, far_field: str, progress=print, k4: float = FlowParams.k4) -> dict:
    section = SectionParams()
    rows = []
    labels = [mesh_label(radius) for radius in radii]  # every radius checked before the first runs
    flow = FlowParams(mach=mach, far_field=far_field, k4=k4)
    for radius, label in zip(radii, labels):
        t0 = time.perf_counter()
        aero = EulerFlow(section, mesh=label, flow=flow)
        res = flutter(aero, section, Transducer("none", 0.0, 1.0))
        if res.ustar_f is None:
            raise InputError(f"no flutter boundary found on {label} in the scan {aero.eigen_analysis().scan[:2]}")
        row = {"radius": radius, "mesh": label, "lift_slope": -float(aero.steady_load_slopes()[0]),
               "ustar_f": res.ustar_f, "omega_f": res.omega_f, "wall_s": time.perf_counter() - t0}
        rows.append(row)
        progress(f"  R = {radius:5g} b  {label:<28s} dC_L/dalpha {row['lift_slope']:.5f}  U*_F {row['ustar_f']:.5f}"
                 f"  omega_F {row['omega_f']:.5f}  ({row['wall_s']:.0f} s)")
    out = {"mach": mach, "far_field": far_field, "k4": k4, "rows": rows}
    if len(rows) >= 2:
        out["limit"] = {k: richardson(rows, k) for k in ("lift_slope", "ustar_f", "omega_f")}
        lim = out["limit"]
        progress(f"  R -> inf (Richardson in 1/R)                   dC_L/dalpha {lim['lift_slope']:.5f}  "
                 f"U*_F {lim['ustar_f']:.5f}  omega_F {lim['omega_f']:.5f}")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.farfield_study", description=__doc__.split("\n\n")[0])
    p.add_argument("--far-field", choices=FAR_FIELDS, default=FlowParams().far_field,
                   help=f"reference state of the far-field condition (default {FlowParams().far_field})")
    p.add_argument("--radii", type=float, nargs="+", default=[20.0, 40.0, 80.0, 160.0, 320.0])
    p.add_argument("--mach", type=float, default=0.10)
    p.add_argument("--k4", type=float, default=FlowParams.k4,
                   help=f"JST fourth-difference coefficient (default {FlowParams.k4:g})")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the rows and the limit to FILE")
    args = p.parse_args(argv)
    try:
        print(f"far-field radius study, {args.far_field} far field, M = {args.mach:g}, wall spacing "
              f"{FIRST_HEIGHT:g} b held, k4 = {args.k4:g}", flush=True)
        out = study(args.radii, args.mach, args.far_field, progress=lambda line: print(line, flush=True), k4=args.k4)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
