"""Offline analysis of a co-simulation recording: the limit cycle, the power and the coupling
statistics from the recording alone, with the same measurement code as `aeroharvest lco`."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from aero_struct import SectionParams, Transducer
from aero_struct.cycles import measure_cycle
from aero_struct.nodes import protocol

from . import bag

#: Measured tail of a recording when the run does not say otherwise (the paper's window).
DEFAULT_WINDOW = 1000.0


def bag_dir(path: str | Path) -> Path:
    """The rosbag2 directory of a run folder (DIR/bag) or the bag directory itself."""
    p = Path(path)
    if (p / "bag").is_dir():
        return p / "bag"
    if p.is_dir():
        return p
    raise FileNotFoundError(f"no recording at {p}")


def run_parameters(bdir: Path) -> dict:
    """structure_node's parameters from its RunInfo message in the recording."""
    for topic, _, msg in bag.read_messages(bdir, topics=[protocol.RUN_INFO]):
        if msg.node == "structure_node":
            return json.loads(msg.parameters_json)
    raise ValueError(f"{bdir}: the recording holds no RunInfo of structure_node")


def end_summary(bdir: Path) -> dict | None:
    """structure_node's end-of-run summary (Event 'end'), None when the run did not end normally."""
    for topic, _, msg in bag.read_messages(bdir, topics=[protocol.EVENTS]):
        if msg.node == "structure_node" and msg.kind == "end":
            return json.loads(msg.detail)
    return None


def analyse(path: str | Path, window: float | None = None) -> dict:
    """Cycle figures (the keys of `aeroharvest lco --json`) and coupling statistics of a recording."""
    bdir = bag_dir(path)
    params = run_parameters(bdir)
    st = bag.committed_states(bdir)
    if len(st.step) < 2:
        raise ValueError(f"{bdir}: fewer than two committed windows were recorded")
    gaps = int(np.count_nonzero(np.diff(st.step) != 1))
    span = float(st.tau[-1] - st.tau[0])
    if window is None:
        window = min(DEFAULT_WINDOW, span)
    section = SectionParams().with_values(**params.get("section", {}))
    transducer = Transducer(params["mount"], params["chi"], params["r"])
    m = measure_cycle(st.tau, st.q[:, 1], st.q[:, 0], st.q[:, 2], st.v, st.power, window,
                      transducer.common_factor(section))
    windows = st.step[1:]
    its = st.coupling_iterations[1:]
    expected = int(round(params["t_end"] / params["dt"]))
    out = {
        **m.as_dict(),
        "ustar": params["ustar"], "mount": params["mount"], "chi": params["chi"], "r": params["r"],
        "coupling": params["coupling"], "accel": params["accel"], "window": window,
        "windows": int(len(windows)), "windows_expected": expected, "complete": bool(windows[-1] == expected),
        "gaps": gaps, "last_step": int(st.step[-1]), "last_tau": float(st.tau[-1]),
        "coupling_iterations_mean": float(np.mean(its)), "coupling_iterations_max": int(np.max(its)),
        "interface_residual_max": float(np.max(st.interface_residual[1:])),
    }
    summary = end_summary(bdir)
    if summary is not None:
        out["wall_per_window_s"] = summary["wall_per_window_s"]
        out["round_trip_median_s"] = summary["round_trip_median_s"]
    return out


def plot(path: str | Path, out_png: str | Path, window: float | None = None) -> Path:
    from .plots import plot_response

    bdir = bag_dir(path)
    params = run_parameters(bdir)
    st = bag.committed_states(bdir)
    res = analyse(path, window)
    title = (f"co-simulation ({params['coupling']}), U* = {params['ustar']:g}, {params['mount']}, "
             f"chi {params['chi']:g}, r {params['r']:g} (from the recording; shaded: measured cycles)")
    span = (res["t_start"], res["t_end"]) if res["cycles"] else None
    return plot_response(st.tau, st.q[:, 1], st.q[:, 0], st.v, out_png, title, span)
