"""Offline analysis of a co-simulation recording: the limit cycle, the power and the coupling
statistics from the recording alone, with the same measurement code as `aeroharvest lco`."""
from __future__ import annotations

import json
from functools import cached_property
from pathlib import Path

import numpy as np

from aero_struct import SectionParams, Transducer
from aero_struct.cycles import differences, measure_cycle
from aero_struct.nodes import protocol

from . import recording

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


class RunRecording:
    """A run's recording, each part read once, on first use: the nodes' parameters (RunInfo),
    structure_node's end summary, the committed states of the full model and of the twin, and the
    twin's largest lag.  Every function below takes one (or the path of a run)."""

    def __init__(self, path: str | Path):
        self.dir = bag_dir(path)
        self._parameters: dict[str, dict] = {}

    def parameters(self, node: str = "structure_node") -> dict:
        """A node's parameters from the RunInfo of its latest start: the first in the last file that
        has one (a resumed run's file: the same case, its own t_end; each scan stops there, as the
        nodes announce themselves at the start)."""
        if node not in self._parameters:
            for path in reversed(recording.mcap_paths(self.dir)):
                found = next((m for _, _, m in recording.read_messages(path, topics=[protocol.RUN_INFO])
                              if m.node == node), None)
                if found is not None:
                    self._parameters[node] = json.loads(found.parameters_json)
                    break
            else:
                raise ValueError(f"{self.dir}: the recording holds no RunInfo of {node}")
        return self._parameters[node]

    @cached_property
    def end_summary(self) -> dict | None:
        """structure_node's end-of-run summary (Event 'end'), None when the run did not end normally."""
        for _, _, msg in recording.read_messages(self.dir, topics=[protocol.EVENTS]):
            if msg.node == "structure_node" and msg.kind == "end":
                return json.loads(msg.detail)
        return None

    @cached_property
    def states(self) -> recording.CommittedStates:
        return recording.committed_states(self.dir)

    @cached_property
    def twin_states(self) -> recording.CommittedStates:
        return recording.committed_states(self.dir, topic=protocol.TWIN_STATE)

    @cached_property
    def max_lag_windows(self) -> int | None:
        lags = [int(m.lag_windows) for _, _, m in recording.read_messages(self.dir, topics=[protocol.TWIN_METRICS])]
        return max(lags) if lags else None

    def common_factor(self) -> float:
        params = self.parameters()
        return Transducer(params["mount"], params["chi"], params["r"]).common_factor(
            SectionParams().with_values(**params.get("section", {})))

    def case(self) -> str:
        p = self.parameters()
        return f"U* = {p['ustar']:g}, {p['mount']}, chi {p['chi']:g}, r {p['r']:g}"


def as_run(path: str | Path | RunRecording) -> RunRecording:
    return path if isinstance(path, RunRecording) else RunRecording(path)


def analyse(path: str | Path | RunRecording, window: float | None = None) -> dict:
    """Cycle figures (the keys of `aeroharvest lco --json`) and coupling statistics of a recording."""
    run = as_run(path)
    params = run.parameters()
    st = run.states
    if len(st.step) < 2:
        raise ValueError(f"{run.dir}: fewer than two committed windows were recorded")
    gaps = int(np.count_nonzero(np.diff(st.step) != 1))
    span = float(st.tau[-1] - st.tau[0])
    if window is None:
        window = min(DEFAULT_WINDOW, span)
    m = measure_cycle(st.tau, st.q[:, 1], st.q[:, 0], st.q[:, 2], st.v, st.power, window, run.common_factor())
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
    summary = run.end_summary
    if summary is not None:
        out["wall_per_window_s"] = summary["wall_per_window_s"]
        out["round_trip_median_s"] = summary["round_trip_median_s"]
    return out


def plot(path: str | Path | RunRecording, out_png: str | Path, res: dict) -> Path:
    """alpha, xi, v of the full model against tau, the cycles analyse() measured (res) shaded."""
    from .plots import plot_response

    run = as_run(path)
    st = run.states
    title = (f"co-simulation ({res['coupling']}), {run.case()} (from the recording; shaded: measured cycles)")
    span = (res["t_start"], res["t_end"]) if res["cycles"] else None
    return plot_response(st.tau, st.q[:, 1], st.q[:, 0], st.v, out_png, title, span)


def compare(path: str | Path | RunRecording, window: float | None = None) -> dict:
    """The twin against the full model from a recording alone: both cycles measured with the same
    code over the same window, and the twin's differences (percent; the phase in degrees)."""
    run = as_run(path)
    twin_params = run.parameters("rom_node")
    fom, rom = run.states, run.twin_states
    if len(rom.step) < 2:
        raise ValueError(f"{run.dir}: the recording holds no twin states (run cosim with --twin)")
    n = min(len(fom.step), len(rom.step))
    span = float(fom.tau[n - 1] - fom.tau[0])
    window = min(DEFAULT_WINDOW, span) if window is None else window
    factor = run.common_factor()

    def meas(st):
        return measure_cycle(st.tau[:n], st.q[:n, 1], st.q[:n, 0], st.q[:n, 2], st.v[:n], st.power[:n], window,
                             factor).as_dict()

    f, r = meas(fom), meas(rom)
    return {"fom": f, "rom": r, "difference": differences(r, f), "last_cycle": last_cycle(fom, rom, n),
            "window": window, "windows": int(len(fom.step) - 1),
            "twin_windows": int(len(rom.step) - 1), "max_lag_windows": run.max_lag_windows,
            "mode": twin_params["mode"], "basis": twin_params["basis"],
            "gaps": int(np.count_nonzero(np.diff(rom.step) != 1))}


def plot_compare(path: str | Path | RunRecording, out_png: str | Path, res: dict) -> Path:
    """The twin beside the full model from the recording (alpha, xi, v against tau), the window that
    compare() measured (res) shaded."""
    from .plots import plot_twin

    run = as_run(path)
    fom, rom = run.states, run.twin_states
    n = min(len(fom.step), len(rom.step))

    def series(st):
        return {"alpha": st.q[:n, 1], "xi": st.q[:n, 0], "v": st.v[:n]}

    title = f"twin ({res['mode']}, basis {res['basis']}) beside the full model, {run.case()} (from the recording)"
    span = (res["fom"]["t_start"], res["fom"]["t_end"]) if res["fom"]["cycles"] else None
    return plot_twin(fom.tau[:n], series(fom), series(rom), out_png, title, span)


def last_cycle(fom, rom, n: int) -> dict | None:
    """The twin's live per-cycle figures at the full model's last completed cycle, recomputed from
    the recording with the twin's own code (harvester_rom.twin.cycle_comparison): they equal the
    last TwinMetrics the twin published with a completed cycle."""
    from harvester_rom.twin import cycle_comparison

    a = fom.q[:n, 1]
    up = np.flatnonzero((a[:-1] < 0.0) & (a[1:] >= 0.0)) + 1  # the window at which alpha crossed upward
    if len(up) < 2:
        return None
    k, kp = up[-1], up[-2]
    t = fom.tau[: k + 1]
    return {"step": int(fom.step[k]), **cycle_comparison(t, a[: k + 1], fom.q[: k + 1, 0], rom.q[: k + 1, 1],
                                                         rom.q[: k + 1, 0], float(fom.tau[k] - fom.tau[kp]))}
