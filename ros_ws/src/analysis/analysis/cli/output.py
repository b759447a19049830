"""The text output of the command line: tables on stdout, progress lines on stderr.  (With --json a
command prints one JSON object instead; the keys are in the README.)"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from aero_struct.cycles import COMPARED

#: The rows of a limit-cycle table: label and key of CycleMeasure.as_dict().
LCO_ROWS = (("alpha [rad]", "alpha"), ("xi", "xi"), ("delta [rad]", "delta"), ("v", "v"),
            ("<p> own reference", "power"), ("<p> common reference", "power_common"), ("period", "period"),
            ("xi/alpha amplitude ratio", "ratio_xi_alpha"), ("phase of xi on alpha [deg]", "phase_xi_alpha_deg"))


def emit_json(obj: dict) -> int:
    print(json.dumps(obj))
    return 0


def march_progress(n: int, tau: float, stats: dict) -> None:
    res = f", BDF2 residual {stats['residual']:.2e}" if "residual" in stats else ""
    wall = f", {stats['wall_s']:.1f} s" if "wall_s" in stats else ""
    print(f"  march: step {n}, tau {tau:.1f}, Newton iterations {stats['newton_iterations']}, "
          f"factorisations {stats['factorisations']}{res}{wall}", file=sys.stderr, flush=True)


def eigenvalue(z: complex) -> str:
    return f"{z.real:+.6f} +/- {abs(z.imag):.6f}i" if z.imag != 0.0 else f"{z.real:+.6f}"


def flutter_line(model: str, transducer, res) -> str:
    if res.ustar_f is None:
        return f"no flutter boundary found: {res.message}"
    tag = "no transducer" if transducer.j is None else \
        f"{transducer.mount} mounting, chi {transducer.chi:g}, r {transducer.r:g}"
    return (f"flutter ({model}, {tag}): U*_F = {res.ustar_f:.6f}, omega_F = {res.omega_f:.6f} per unit tau "
            f"({res.spectra} spectra)")


def lco_table(head: str, m, wall: float) -> None:
    print(head)
    for name, key in LCO_ROWS + (("max |alpha| over the record", "alpha_max_record"),):
        print(f"  {name:<28s} {getattr(m, key):.6g}")
    print(f"  wall time {wall:.2f} s", file=sys.stderr)


def modes_table(case, modes, decay_rate: float | None) -> None:
    print(f"modes ({case.label()}); shares of plunge/pitch/flap in the structural part")
    print(f"  {'eigenvalue':<26s} {'type':<5s} {'kind':<12s} plunge  pitch   flap")
    for m in modes:
        print(f"  {eigenvalue(m.eigenvalue):<26s} {m.type:<5s} {m.kind:<12s} {m.shares[0]:.3f}   {m.shares[1]:.3f}   "
              f"{m.shares[2]:.3f}")
    if decay_rate is not None:
        print(f"  (-1/(U* r) = {-decay_rate:+.6f})")


def rom_table(out: dict, model: str, basis: str, ustar: float) -> None:
    print(f"reduced model ({model}, basis {basis} at U* = {out['basis_at']:g}, operators at U* = "
          f"{ustar:g}): {out['m']} coordinates, built in {1e3 * out['build_s']:.1f} ms")
    print(f"  biorthonormality error {out['biorthonormality_error']:.2e}, max|B_r|/max|C_r| {out['b_over_c']:.2e}")
    print(f"  {'role':<12s} {'eigenvalue':<26s} {'type':<5s} plunge  pitch   flap")
    for mode in out["modes"]:
        z = complex(mode["real"], mode["imag"])
        sh = mode["shares"]
        print(f"  {mode['role']:<12s} {eigenvalue(z):<26s} {mode['type']:<5s} {sh['plunge']:.3f}   {sh['pitch']:.3f}"
              f"   {sh['flap']:.3f}")
    if out.get("forced_shift") is not None:
        at = " (the full model's first-harmonic cycle frequency)" if out.get("basis") == "forced:harmonic" else ""
        print(f"  {'forced':<12s} the response to the cubic spring at i {out['forced_shift']:.6f}{at} (not a mode)")
    if "first_harmonic" in out:
        h = out["first_harmonic"]
        print("  first-harmonic cycle of the cubic spring (no march); the basis's difference in percent")
        print(f"  {'quantity':<24s} {'full model':>12s} {'basis':>12s} {'difference':>11s}")
        for label, key in (row for row in LCO_ROWS if row[1] != "power_common"):
            print(f"  {label:<24s} {h['fom'][key]:12.6g} {h['rom'][key]:12.6g} {h['rom_error_percent'][key]:+11.2f}")
        c = {k: complex(*v) for k, v in h["flutter_cubic"].items()}
        print(f"  cubic of the flutter pair on the full model (psi^H ...): direct {c['direct']:.4e} (spring "
              f"{c['spring']:.4e}, flow {c['flow']:.4e}); slaved quadratic, not in the ROM, {c['slaved']:.4e} = "
              f"{c['slaved_over_flow']:.3f} x flow")


def projection_table(out: dict, basis: str, m: int, ustar: float) -> None:
    print(f"projection of the full model's cycle onto the basis {basis} ({m} coordinates), U* = "
          f"{ustar:g}; differences from the full model in percent (the phase in degrees)")
    print(f"  {'quantity':<24s} {'full model':>12s} {'projected':>11s} {'reduced march':>14s}")
    for key in COMPARED:
        print(f"  {key:<24s} {out['fom'][key]:12.6g} {out['projected_error_percent'][key]:+11.2f} "
              f"{out['rom_error_percent'][key]:+14.2f}")


def report_table(res: dict) -> None:
    print(f"  windows {res['windows']} of {res['windows_expected']}"
          f"{'' if res['complete'] else ' (incomplete)'}, gaps {res['gaps']}, coupling iterations mean "
          f"{res['coupling_iterations_mean']:.3f} max {res['coupling_iterations_max']}, "
          f"interface residual max {res['interface_residual_max']:.2e}")
    if "wall_per_window_s" in res:
        print(f"  wall time per window {1e3 * res['wall_per_window_s']:.3f} ms, "
              f"round trip median {1e3 * res['round_trip_median_s']:.3f} ms")
    print(f"  limit cycle over the last {res['window']:g}: {res['status']}, {res['cycles']} whole cycles")
    for name, key in LCO_ROWS:
        print(f"  {name:<28s} {res[key]:.6g}")


def compare_table(res: dict) -> None:
    print(f"twin ({res['mode']}, basis {res['basis']}) against the full model, from the recording "
          f"(last {res['window']:g}; twin windows {res['twin_windows']} of {res['windows']}, max lag "
          f"{res['max_lag_windows']} windows)")
    print(f"  {'quantity':<24s} {'full model':>12s} {'twin':>12s} {'difference':>11s}")
    for key in COMPARED:
        unit = " deg" if key == "phase_xi_alpha_deg" else " %"
        print(f"  {key:<24s} {res['fom'][key]:12.6g} {res['rom'][key]:12.6g} {res['difference'][key]:+10.2f}{unit}")


def status_lines(st: dict) -> None:
    """aeroharvest status: the run's state, its progress and each process."""
    done, total = st["windows_done"], st["windows"]
    prog = f", window {done} of {total} (tau {st['tau']:.6g})" if done is not None else ""
    rate = f", {1e3 * st['wall_per_window_s']:.2f} ms a window" if st["wall_per_window_s"] else ""
    if st.get("resumed_from"):
        prog += f", resumed from window {st['resumed_from']}"
    if st["status"] == "running":
        left = st["expected_end_in_s"]
        end = f", expected end in {left:.0f} s" if left is not None else ""
        print(f"run {st['run_dir']}: running for {st['wall_s']:.1f} s{prog}{rate}{end}")
    else:
        last = f", last committed window {st['last_window']}" if st["last_window"] is not None else ""
        wall = f", {st['wall_s']:.1f} s" if st["wall_s"] is not None else ""
        why = st["cause"] or "the launcher and every node are gone without writing the run's end"
        since = f", resumed from window {st['resumed_from']}" if st.get("resumed_from") else ""
        print(f"run {st['run_dir']}: {st['status']} ({why}){last}{since}{wall}")
    procs = [("launcher", st["launcher"])] + list(st["nodes"].items())
    print("  " + "; ".join(f"{name} pid {p['pid']} {'alive' if p['alive'] else 'ended'}"
                           + (f" ({p['outcome']})" if p.get("outcome") else "") for name, p in procs))


def powermap_lines(res: dict) -> None:
    c = res["counts"]
    print(f"power map ({res['aero']} {res['model']}, {res['mount']}, U* = {res['ustar']:g}): "
          f"{len(res['chi'])} x {len(res['r'])} cells, {c['stable']} stable, {c['settled']} settled, "
          f"{c['growing']} growing, {c['decayed']} decayed, {c['failed']} failed; {res['wall_s']:.1f} s")
    if res["full_model_cells"]:
        from ..powermap import full_model_phrase

        print(f"  {full_model_phrase(res['full_model_cells'])} (the line in "
              f"{Path(res['csv']).parent / 'lco' / 'results.csv'})")
    for name, o in (("optimum cell", res["optimum"]), ("refined optimum", res["refined"])):
        if o:
            print(f"  {name:<16s} chi {o['chi']:.4g}, r {o['r']:.4g}: power_common {o['power_common']:.6g}")
    print(f"  {res['csv']}, {res['plot']}")
