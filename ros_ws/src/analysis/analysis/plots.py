"""Figures as PNG (matplotlib, Agg backend: no display needed)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_response(t: np.ndarray, alpha: np.ndarray, xi: np.ndarray, v: np.ndarray, path: str | Path,
                  title: str = "", window: tuple[float, float] | None = None) -> Path:
    """alpha, xi and v against tau, from rest to the cycle; the measured span shaded."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for ax, y, label in zip(axes, (alpha, xi, v), (r"$\alpha$ [rad]", r"$\xi = h/b$", r"$v$")):
        ax.plot(t, y, lw=0.6, color="C0")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if window is not None:
            ax.axvspan(*window, color="C1", alpha=0.12, lw=0)
    axes[-1].set_xlabel(r"$\tau = Ut/b$")
    if title:
        axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_twin(t: np.ndarray, full: dict[str, np.ndarray], twin: dict[str, np.ndarray], path: str | Path,
              title: str = "", window: tuple[float, float] | None = None) -> Path:
    """The twin beside the full model, alpha, xi and v against tau (full solid, twin dashed): on the
    left the whole run with the measured span shaded; on the right the last two whole cycles of
    each, each aligned on its own upward crossing of alpha (the periods differ, so the absolute
    phase after many cycles says nothing: the paper's section 4.8 shows the orbits so)."""
    from aero_struct.cycles import upward_crossings

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex="col", gridspec_kw={"width_ratios": (2.2, 1)})
    styles = ((full, dict(lw=0.7, color="C0", label="full model")),
              (twin, dict(lw=0.7, color="C3", ls="--", label="twin (reduced model)")))
    labels = (r"$\alpha$ [rad]", r"$\xi = h/b$", r"$v$")
    for row, (key, label) in enumerate(zip(("alpha", "xi", "v"), labels)):
        left, right = axes[row]
        for series, style in styles:
            left.plot(t, series[key], **style)
            c = upward_crossings(t, series["alpha"])
            if len(c) >= 3:
                sel = (t >= c[-3]) & (t <= c[-1])
                right.plot(t[sel] - c[-3], series[key][sel], **style)
        left.set_ylabel(label)
        for ax in (left, right):
            ax.grid(alpha=0.3)
        if window is not None:
            left.axvspan(*window, color="C1", alpha=0.12, lw=0)
    axes[0, 0].legend(loc="upper left", fontsize=8)
    axes[-1, 0].set_xlabel(r"$\tau = Ut/b$")
    axes[-1, 1].set_xlabel(r"$\tau$ from each model's upward crossing")
    axes[0, 1].set_title("the last two cycles", fontsize=9)
    if title:
        axes[0, 0].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
