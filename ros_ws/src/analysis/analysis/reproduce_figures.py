"""The figures of `aeroharvest reproduce` in the manner of the paper's Figures A, C and D (Figure
B is analysis.powermap.plot), as PNG.  No ROS."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from aero_struct.cycles import upward_crossings

from . import paper_values as pv
from .plots import plt

NAMES = {"strip": "strip theory", "euler": "flow model"}
#: Figure D's left panel: from rest over the growth onto the cycle (about 13 periods)
FIG_D_REST = 1000.0


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def figure_a(rows: list[dict], aeros, path: Path) -> Path:
    """U*_F against r for each mounting (a panel each), a colour per chi: strip theory solid, the
    flow model dashed with markers, each model's baseline a horizontal line."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=False)
    for ax, mount in zip(axes, ("plunge", "pitch", "flap")):
        for aero in aeros:
            style = dict(ls="-", marker=None) if aero == "strip" else dict(ls="--", marker="o", ms=4)
            base = next((r["ustar_f"] for r in rows if r["aero"] == aero and r["mount"] == "none"), None)
            if base is not None:
                ax.axhline(base, color="grey", lw=0.8, ls=style["ls"])
            for i, chi in enumerate(pv.FLUTTER_CHI):
                pts = [(r["r"], r["ustar_f"]) for r in rows if r["aero"] == aero and r["mount"] == mount
                       and r["chi"] == chi and r["ustar_f"] is not None]
                if pts:
                    x, y = zip(*pts)
                    ax.plot(x, y, color=f"C{i}", label=f"{NAMES[aero]}, chi {chi:g}", **style)
        ax.set_xscale("log")
        ax.set_xlabel(r"load resistance $r$")
        ax.set_title(f"transducer on the {mount}", fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(r"flutter boundary $U^*_F$")
    axes[0].legend(fontsize=7, loc="best")
    return _save(fig, path)


def figure_c(rows: list[dict], aeros, path: Path) -> Path:
    """alpha, v and <p> against U*: strip theory full (solid) and reduced (dashed), the flow model's
    full (filled) and reduced (open) model, the paper's printed flow-model values in grey (full x, reduced +)."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.0))
    styles = {("strip", "fom"): dict(color="C0", ls="-"), ("strip", "rom"): dict(color="C0", ls="--"),
              ("euler", "fom"): dict(color="C3", ls="none", marker="o"),
              ("euler", "rom"): dict(color="C3", ls="none", marker="o", mfc="none")}
    for ax, key, label in zip(axes, ("alpha", "v", "power"), (r"$\alpha$ [rad]", r"$v$",
                                                               r"$\langle \bar p \rangle$ (own reference)")):
        for aero in aeros:
            for model in ("fom", "rom"):
                pts = [(r["ustar"], r[key]) for r in rows if r["aero"] == aero and r["model"] == model
                       and r[key] is not None]
                if pts:
                    ax.plot(*zip(*pts), label=f"{NAMES[aero]}, {'full' if model == 'fom' else 'reduced'}",
                            **styles[(aero, model)])
        i = pv.LCO_KEYS.index(key)
        for model, marker in (("fom", "x"), ("rom", "+")):
            ax.plot(list(pv.LCO), [pv.LCO[u][model][i] for u in pv.LCO], marker, color="grey", ms=7,
                    label=f"the paper, flow model, {'full' if model == 'fom' else 'reduced'}")
        ax.set_xlabel(r"$U^*$")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("limit cycle, plunge mounting, chi 0.2, r 1, beta 100", fontsize=10)
    return _save(fig, path)


def figure_d(histories: dict, path: Path) -> Path:
    """Pitch and plunge at U* 7 from each (aero, model) -> .npz history: left from rest to the
    cycle (the first FIG_D_REST tau), right the last two whole cycles, each aligned on its own upward
    crossing of alpha."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 6), sharex="col", gridspec_kw={"width_ratios": (2.2, 1)})
    colours = {("strip", "fom"): "C0", ("strip", "rom"): "C2", ("euler", "fom"): "C3", ("euler", "rom"): "C1"}
    for (aero, model), file in sorted(histories.items()):
        h = np.load(file)
        t, style = h["t"], dict(lw=0.7, color=colours[(aero, model)], ls="-" if model == "fom" else "--",
                                label=f"{NAMES[aero]}, {'full' if model == 'fom' else 'reduced'}")
        c = upward_crossings(t, h["alpha"])
        rest = t <= FIG_D_REST
        for row, key in enumerate(("alpha", "xi")):
            axes[row, 0].plot(t[rest], h[key][rest], **style)
            if len(c) >= 3:
                sel = (t >= c[-3]) & (t <= c[-1])
                axes[row, 1].plot(t[sel] - c[-3], h[key][sel], **style)
    for row, label in enumerate((r"$\alpha$ [rad]", r"$\xi = h/b$")):
        axes[row, 0].set_ylabel(label)
        for ax in axes[row]:
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper left")
    axes[1, 0].set_xlabel(r"$\tau$")
    axes[1, 1].set_xlabel(r"$\tau$ from each model's upward crossing")
    axes[0, 0].set_title("U* = 7, plunge mounting, chi 0.2, r 1: from rest", fontsize=10)
    axes[0, 1].set_title("two settled cycles", fontsize=10)
    return _save(fig, path)
