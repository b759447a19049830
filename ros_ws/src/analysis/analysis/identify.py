"""The modes of a recorded response, identified from the recorded motion and voltage alone, as a
flight-test engineer identifies them from measurements (no model inside), with the model's own
eigenvalues at the run's parameters beside them.

The eigensystem realisation algorithm (Juang and Pappa 1985) on the free response: the outputs
y_k = (xi, alpha, delta, v)(tau_0 + k h), each channel divided by its rms, make the block Hankel
matrices H0 = [y_(i+j)] and H1 = [y_(i+j+1)] (ROWS block rows, the rest of the record in columns);
with H0 = U S V^T truncated to the order n,

    A_n = S^-1/2 U_n^T H1 V_n S^-1/2,    lambda = log(z) / h   for each eigenvalue z of A_n,

and a pair's frequency omega = Im lambda (per unit tau), damping ratio zeta = -Re lambda / |lambda|
and decay Re lambda.  The order is the largest drop of the singular values, s_k / s_(k+1) over
k <= MAX_ORDER (rounded up to even), unless given; the stabilisation diagram shows the modes of every
even order up to MAX_ORDER, a mode stable where the order below has one within 1 % in omega and 5 %
in zeta.  The record is sampled every h = STEP tau (from the recording's dt), which keeps the
Nyquist frequency pi / h above the flap frequency and the Hankel matrix small.

A record is a co-simulation's recording (its committed states; with a gust, the free response
starts where the gust ends) or a march's `lco --history` file.  --noise adds white Gaussian noise of
rms (the channel's rms) 10^(-SNR/20) to every channel before the identification (seed NOISE_SEED:
the same noise every run).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aero_struct import InputError
from aero_struct.stability import match_one_to_one

#: sampling step of the identification in tau (the record decimated to it)
STEP = 1.0
#: block rows of the Hankel matrix (ROWS STEP = 150 tau: two periods of the flutter mode)
ROWS = 150
#: the highest order the singular values are searched to, and the stabilisation diagram's
MAX_ORDER = 24
#: the default order: the singular values above RANK_REL of the first, at most MAX_ORDER (measured on
#: strip theory at U* 6: order 16 puts the two coupled pairs 0.6 to 0.7 % off in omega, order 24
#: within 0.05 %; with noise the extra orders take the noise, in modes of small share)
RANK_REL = 1e-7
#: a mode is reported when its share of the response's energy is at least this
SHARE_MIN = 1e-3
#: an identified mode is matched to an eigenvalue of the model within this relative distance
MATCH_REL = 0.3
#: the seed of --noise
NOISE_SEED = 20261217
#: a mode is stable in the diagram where the order below has one this close (omega, zeta relative)
STABLE_OMEGA, STABLE_ZETA = 0.01, 0.05
#: the channels of a record
CHANNELS = ("xi", "alpha", "delta", "v")


@dataclass
class Record:
    """Outputs y (N x 4: xi, alpha, delta, v) at tau (uniform), the case (the run's parameters),
    where the free response starts and what the record is."""

    tau: np.ndarray
    y: np.ndarray
    case: dict
    free_from: float
    source: str


def read_record(path: str | Path) -> Record:
    """A recording (a run folder or its bag) or an `lco --history` .npz."""
    p = Path(path)
    if p.suffix == ".npz":
        if not p.is_file():
            raise InputError(f"no history file at {p}")
        with np.load(p) as d:
            if "case" not in d:
                raise InputError(f"{p}: the history holds no case (written before lco --history recorded it)")
            case = json.loads(str(d["case"]))
            tau = np.asarray(d["t"], dtype=float)
            return Record(tau, np.column_stack([d[c] for c in CHANNELS]), case, _free_from(case, tau), f"history {p}")
    from . import recording
    from .report import RunRecording

    try:
        run = RunRecording(p)
        st = run.states
        s, f = run.parameters("structure_node"), run.parameters("flow_node")
    except (FileNotFoundError, ValueError, recording.RecordingError) as err:
        raise InputError(f"identify: {err}") from None
    case = {**s, "aero": f.get("aero", "strip"), **{k: f.get(k) for k in ("mach", "mesh", "far_field")},
            "gust": f.get("gust")}
    return Record(st.tau, np.column_stack([st.q, st.v]), case, _free_from(case, st.tau), f"recording {run.dir}")


def _free_from(case: dict, tau: np.ndarray) -> float:
    """Where the free response starts: the end of a 1-cos or sine gust, else the record's start (a
    run from the initial disturbance, or with a gust that does not end: give --from)."""
    if not case.get("gust"):
        return float(tau[0])
    from aero_struct.gust import parse_gust

    gust = parse_gust(case["gust"])
    active = tau[np.abs(gust(tau)) > 0.0]
    return float(active[-1]) if active.size and gust.kind in ("1-cos", "sine") else float(tau[0])


def add_noise(y: np.ndarray, snr_db: float) -> np.ndarray:
    """y plus white Gaussian noise on each channel of rms (the channel's rms) 10^(-snr/20)."""
    rng = np.random.default_rng(NOISE_SEED)
    rms = np.sqrt(np.mean(y**2, axis=0))
    return y + rng.standard_normal(y.shape) * rms * 10.0 ** (-snr_db / 20.0)


def era(y: np.ndarray, h: float, order: int | None = None, rows: int = ROWS) -> dict:
    """ERA on the free response y (N x m, sampled every h): eigenvalues lambda of the chosen order
    with each mode's share of the response's energy, and the singular values; order None: every
    singular value above the noise floor, at most MAX_ORDER (module docstring)."""
    n_samples, m = y.shape
    cols = n_samples - rows
    if cols < rows:
        raise InputError(f"identify: the free response holds {n_samples} samples at {h:g} tau; at least "
                         f"{2 * rows + 1} are needed ({2 * rows * h:g} tau)")
    scale = np.sqrt(np.mean(y**2, axis=0))
    y = y / np.where(scale > 0.0, scale, 1.0)
    idx = np.arange(rows)[:, None] + np.arange(cols)[None, :]
    H0 = y[idx].transpose(0, 2, 1).reshape(rows * m, cols)
    H1 = y[idx + 1].transpose(0, 2, 1).reshape(rows * m, cols)
    U, s, Vt = np.linalg.svd(H0, full_matrices=False)
    if order is None:
        k = int(np.count_nonzero(s[:MAX_ORDER] > RANK_REL * s[0]))
        order = max(2, k + k % 2)
    if not 1 <= order <= s.size:
        raise InputError(f"--order must be from 1 to {s.size}, got {order}")

    def eig(n: int, energy: bool = False):
        root = np.sqrt(s[:n])
        A = (U[:, :n].T @ H1 @ Vt[:n].T) / root[:, None] / root[None, :]
        z, W = np.linalg.eig(A)
        lam = np.log(z.astype(complex)) / h
        if not energy:
            return lam
        # each mode's output at the first sample (C W c) and its energy over the record
        C, x0 = U[:m, :n] * root, root * Vt[:n, 0]
        c = np.linalg.solve(W, x0)
        amp = np.linalg.norm(C @ W, axis=0) * np.abs(c)
        r2 = np.minimum(np.abs(z) ** 2, 1.0 + 1e-12)
        sums = np.where(np.abs(r2 - 1.0) < 1e-12, float(n_samples), (1.0 - r2**n_samples) / (1.0 - r2))
        e = amp**2 * sums
        return lam, e / e.sum()

    lam, share = eig(order, energy=True)
    return {"lam": lam, "share": share, "order": order, "singular_values": s[:MAX_ORDER + 1], "eig": eig}


def pairs(lam: np.ndarray) -> list[complex]:
    """The oscillatory eigenvalues, one per pair (Im > 0), by frequency."""
    return sorted((complex(z) for z in lam if z.imag > 1e-6), key=lambda z: z.imag)


def zeta(z: complex) -> float:
    return -z.real / abs(z)


def stabilisation(eig, max_order: int = MAX_ORDER) -> list[dict]:
    """The pairs of every even order up to max_order, each marked stable or not (module docstring)."""
    out, below = [], []
    for n in range(2, max_order + 1, 2):
        now = pairs(eig(n))
        for z in now:
            stable = any(abs(z.imag - b.imag) <= STABLE_OMEGA * b.imag and abs(zeta(z) - zeta(b)) <= STABLE_ZETA *
                         max(abs(zeta(b)), 1e-3) for b in below)
            out.append({"order": n, "omega": z.imag, "zeta": zeta(z), "stable": stable})
        below = now
    return out


def model_eigenvalues(case: dict) -> np.ndarray:
    """The oscillatory eigenvalues of the coupled Jacobian at the run's own parameters (strip theory:
    all of them; the flow model: its mode table)."""
    from aero_struct import CoupledSystem, SectionParams, Transducer
    from euler_flow.registry import make_aero

    section = SectionParams().with_values(**(case.get("section") or {}))
    options = {k: case.get(k) for k in ("mach", "mesh", "far_field")} if case.get("aero") == "euler" else {}
    aero = make_aero(case.get("aero", "strip"), section, **options)
    tr = Transducer(case["mount"], case["chi"] if case.get("chi") is not None else 0.2,
                    case["r"] if case.get("r") is not None else 1.0)
    system = CoupledSystem(section, tr, aero, case["ustar"])
    lam = np.array([m.eigenvalue for m in aero.eigen_analysis().mode_table(system)])
    return lam[lam.imag > 1e-6]


def identify(path: str | Path, t_from: float | None = None, t_to: float | None = None, order: int | None = None,
             noise_db: float | None = None) -> dict:
    """The identified modes of a record with the model's eigenvalues beside them (JSON of
    `aeroharvest identify`)."""
    rec = read_record(path)
    t0 = rec.free_from if t_from is None else float(t_from)
    t1 = float(rec.tau[-1]) if t_to is None else float(t_to)
    if not rec.tau[0] <= t0 < t1 <= rec.tau[-1] + 1e-9:
        raise InputError(f"identify: --from {t0:g} and --to {t1:g} must lie in the record's [{rec.tau[0]:g}, "
                         f"{rec.tau[-1]:g}] in that order")
    dt = float(np.median(np.diff(rec.tau)))
    every = max(1, int(round(STEP / dt)))
    keep = (rec.tau >= t0 - 1e-9) & (rec.tau <= t1 + 1e-9)
    y = rec.y[keep][::every]
    if noise_db is not None:
        y = add_noise(y, noise_db)
    h = every * dt
    res = era(y, h, order)
    model = model_eigenvalues(rec.case)
    share = {complex(z): float(w) for z, w in zip(res["lam"], res["share"])}
    found = [z for z in pairs(res["lam"]) if share[z] >= SHARE_MIN]
    counterpart = match_one_to_one(found, model, MATCH_REL)
    modes = []
    for i, z in enumerate(found):
        e = complex(model[counterpart[i]]) if i in counterpart else None
        modes.append({"omega": z.imag, "zeta": zeta(z), "decay": z.real, "share": share[z],
                      "eigen_real": None if e is None else e.real, "eigen_imag": None if e is None else e.imag,
                      "omega_diff_pct": None if e is None else 100.0 * (z.imag / e.imag - 1.0),
                      "zeta_diff_pct": None if e is None else 100.0 * (zeta(z) / zeta(e) - 1.0)})
    return {"modes": modes, "order": res["order"], "singular_values": [float(v) for v in res["singular_values"]],
            "from": t0, "to": t1, "step": h, "samples": int(y.shape[0]), "noise_db": noise_db,
            "source": rec.source, "case": {k: rec.case.get(k) for k in ("aero", "ustar", "mount", "chi", "r", "gust")},
            "eigen": [[float(e.real), float(e.imag)] for e in model],
            "stabilisation": stabilisation(res["eig"], min(MAX_ORDER, len(res["singular_values"]) - 1))}


def plot(res: dict, path: str | Path) -> Path:
    """The stabilisation diagram: the identified pairs' frequency against the order (filled where
    stable), the model's eigenvalues as lines, the chosen order marked, the singular values beside."""
    from .plots import plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.5), gridspec_kw={"width_ratios": [2.2, 1]})
    st = res["stabilisation"]
    for stable, style in ((False, dict(marker="o", mfc="none", color="0.55")), (True, dict(marker="o", color="C0"))):
        pts = [(p["omega"], p["order"]) for p in st if p["stable"] == stable]
        if pts:
            ax.plot(*zip(*pts), ls="none", ms=5, label="stable" if stable else "not stable", **style)
    for _, imag in res["eigen"]:
        ax.axvline(imag, color="C3", lw=0.8, ls="--")
    ax.axhline(res["order"], color="k", lw=0.6)
    ax.set_xlabel(r"$\omega$ (per unit $\tau$); dashed: the eigen-analysis")
    ax.set_ylabel("model order")
    ax.set_title(f"stabilisation diagram ({res['case']['aero']}, U* = {res['case']['ustar']:g})", fontsize=10)
    ax.legend(fontsize=8)
    s = np.array(res["singular_values"])
    bx.semilogy(np.arange(1, s.size + 1), s / s[0], "o-", ms=3)
    bx.axvline(res["order"] + 0.5, color="k", lw=0.6)
    bx.set_xlabel("k")
    bx.set_ylabel(r"$s_k / s_1$")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
