"""Mode classification and the named bases, by rule and never by index (paper section 3,
docs/rom_method.md, section 2).

For a right eigenvector phi with state weights d (``state_weights``) and its left vector psi:

    structural fraction  f_s = sum_{i in q, q'} |d_i phi_i|^2 / sum_i |d_i phi_i|^2,
    structural participation  p_s = sum_{i in q, q'} |conj(psi_i) phi_i| / sum_i |conj(psi_i) phi_i|,
    far-field participation  p_f: the same sum over the far field's states (AeroModel.far_field_states),
    share of freedom j   s_j = (|phi_j|^2 + |phi_{j+3}|^2) / sum_k (|phi_k|^2 + |phi_{k+3}|^2),
    electrical participation  p_v = |conj(psi_v) phi_v| / sum_i |conj(psi_i) phi_i|.

Which of f_s and p_s decides "structural" is the *measure* of the classification (``classify``):
'norm' (f_s >= structural_min) where the state weights are known, i.e. strip theory (its Wagner
weights), an aerodynamic model with ``norm_weights()``, or weights passed explicitly; otherwise
'participation' (p_s >= participation_min).  The participation needs no weights, is invariant
under any scaling of the states, and is what euler_flow.modes.mode_table uses: on the flow model
the unweighted f_s of the coupled pairs is only 1e-3..5e-3 (the flow's many entries dominate the
norm), while p_s is 0.4..0.9 for them and below 1e-3 for the convected flow modes (32x10, U* = 7).
A mode is flap-dominated when s_delta is its largest share.  With omega_F the Im lambda of the least
damped structural pair that is not flap-dominated,
the *eligible* pairs are the structural, not flap-dominated pairs with Im lambda > omega_F / 3
(this excludes the flow's lag modes, which are real or nearly so).  The named bases:

    paper        the flutter pair and the second pair: the two least damped eligible pairs
    pairs:N      the N least damped eligible pairs (pairs:2 is paper)
    +flap        paper and the least damped structural flap-dominated pair
    +electrical  paper and the electrical mode: the largest p_v, which must exceed
                 electrical_min (the flow model: the real mode of largest p_v, at least
                 electrical_min_participation) (the transducer pole; a shift-invert solver finds it only
                 with a shift near -1/(U* r): FlowEigen.eigensolver(..., transducer_pole=True))
    +lag         paper and the plunge lag mode: the least damped real structural mode with
                 plunge the largest share
    +all         paper and the three above
    auto         the model's: forced where the aerodynamic model has far-field states of its own (the
                 flow model's wake far field, whose spectrum has no second pair of the section),
                 else paper (default_basis)
    forced       the flutter pair and the forced pair, the system's response to the cubic spring at
                 the flutter frequency (not a mode: basis.with_forced_pair); it needs no second
                 eligible pair, so it is defined where the paper's is not
    forced:harmonic  the same with the forced pair at the full model's first-harmonic cycle
                 frequency (harmonic.py) instead of the flutter pair's: the reduced model's first-
                 harmonic cycle is then the full model's (a fixed point of a few forced pairs:
                 model.forced_at_harmonic)

A retained mode whose far-field participation exceeds far_field_max is refused (ModeSelectionError):
it is a mode of the boundary, not of the section.  The flow model's wake far field has a family of
them, the wake's continuous spectrum on a line of finite length, between the flutter pair and the
flow's damped modes (96x32, U* 7: p_f 0.50 to 0.73; the flutter pair 0.016, the flap pair 0.001),
so the paper's basis is not defined there (docs/euler_model.md, Far field).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from aero_struct.checks import InputError
from aero_struct.coupled import CoupledSystem
from aero_struct.section import FREEDOMS

from .eigen import Eigenpairs
from .shape import eigenvector_shape

BASES = ("auto", "paper", "+flap", "+electrical", "+lag", "+all", "pairs:N", "forced", "forced:harmonic")


class ModeSelectionError(InputError):
    """The spectrum holds no mode that a basis asks for (a basis the case cannot have: the command
    line reports it in one line with exit code 2)."""


class FewPairsError(ModeSelectionError):
    """The spectrum holds fewer eligible pairs than the basis asks for (a wider eigen-search may find them)."""


@dataclass(frozen=True)
class SelectionParams:
    """structural_min: smallest structural fraction of a structural mode; frequency_fraction:
    an eligible pair oscillates faster than this fraction of the flutter frequency;
    electrical_min: smallest electrical participation of the electrical mode under the 'norm'
    measure (strip theory, U* = 7, r = 1: 0.865 for the transducer pole, <= 0.017 for every other
    mode); electrical_min_participation: the same under the 'participation' measure, where the pole
    is the real mode of largest electrical participation (U* = 7: 16x8 0.711 at -0.1439, 32x10 0.620
    at -0.1449, 96x32 0.912 at -0.1430, every other real mode <= 0.02; on 96x32 with the geometric
    rings of before it hybridised with the flow's real modes, 0.222 at -0.1400, next 0.095 at
    -0.1475); participation_min: smallest structural participation of a
    structural mode under the 'participation' measure (euler_flow.modes.STRUCTURAL_MIN: the
    flow's convected modes have < 1e-3, the coupled pairs 0.02 to 0.95)."""

    structural_min: float = 0.1
    frequency_fraction: float = 1.0 / 3.0
    electrical_min: float = 0.5
    participation_min: float = 0.02
    electrical_min_participation: float = 0.1
    far_field_max: float = 0.25

    def is_structural(self, mode: "ModeInfo") -> bool:
        """The structural test of the mode's own measure (module doc)."""
        if mode.measure == "participation":
            return mode.structural_participation >= self.participation_min
        return mode.structural_fraction >= self.structural_min


def state_weights(system: CoupledSystem) -> np.ndarray:
    """Weights d of the structural fraction: 1 for q, q', v, and the aerodynamic model's own for its
    states (AeroModel.norm_weights: strip theory weights each Wagner state w_i^(k) by eps_k, since
    unweighted the Wagner entries dominate), else 1."""
    d = np.ones(system.n)
    own = system.aero.norm_weights()
    if own is not None:
        d[system.iw] = np.asarray(own, dtype=float)
    return d


@dataclass(frozen=True)
class ModeInfo:
    """One mode (Im lambda >= 0 member of a pair) of an Eigenpairs, column ``index``."""

    index: int
    eigenvalue: complex
    type: str  # 'pair' or 'real'
    structural_fraction: float
    shares: tuple[float, float, float]  # plunge, pitch, flap
    electrical: float
    structural_participation: float
    measure: str  # 'norm' or 'participation': which one decides "structural" (module doc)
    ratio_xi_alpha: float  # |phi_xi| / |phi_alpha| of the eigenvector
    phase_xi_alpha_deg: float  # arg(phi_xi / phi_alpha), positive when xi leads
    far_field: float = 0.0  # p_f, the participation in the far field's states (module doc)

    @property
    def dominant(self) -> str:
        return FREEDOMS[int(np.argmax(self.shares))]

    def as_dict(self) -> dict:
        d = asdict(self)
        lam = d.pop("eigenvalue")
        d.update(real=float(lam.real), imag=float(lam.imag), dominant=self.dominant)
        d["shares"] = dict(zip(FREEDOMS, self.shares))
        return d


MEASURES = ("auto", "norm", "participation")


def structural_measure(system: CoupledSystem, weights: np.ndarray | None = None, measure: str = "auto") -> str:
    """'norm' or 'participation' (module doc); 'auto': 'norm' when the weights are known (given,
    or the aerodynamic model's norm_weights, as strip theory's), else 'participation'."""
    if measure not in MEASURES:
        raise InputError(f"unknown structural measure {measure!r}; choose one of {', '.join(MEASURES)}")
    if measure != "auto":
        return measure
    known = weights is not None or system.aero.norm_weights() is not None
    return "norm" if known else "participation"


def classify(eig: Eigenpairs, system: CoupledSystem, weights: np.ndarray | None = None,
             measure: str = "auto") -> list[ModeInfo]:
    """ModeInfo of every mode of eig (module doc), least damped first; measure: which of the
    structural fraction and the structural participation decides "structural" (structural_measure)."""
    which = structural_measure(system, weights, measure)
    d = state_weights(system) if weights is None else np.asarray(weights, dtype=float)
    phi, psi = eig.phi, eig.psi
    wn = np.abs(d[:, None] * phi) ** 2
    frac = wn[0:6].sum(axis=0) / wn.sum(axis=0)
    a2 = np.abs(phi) ** 2
    sh = a2[0:3] + a2[3:6]
    sh = sh / np.where(sh.sum(axis=0) > 0.0, sh.sum(axis=0), 1.0)
    part = np.abs(psi.conj() * phi)
    elec = part[system.iv] / part.sum(axis=0)
    spart = part[0:6].sum(axis=0) / part.sum(axis=0)
    ff = system.aero.far_field_states()
    far = np.zeros(eig.n_modes) if ff is None else part[np.arange(system.n)[system.iw][ff]].sum(axis=0)
    far = far / part.sum(axis=0)
    out = []
    for k in range(eig.n_modes):
        ratio, phase = eigenvector_shape(phi[:, k])
        out.append(ModeInfo(
            index=k, eigenvalue=complex(eig.lam[k]), type="real" if eig.is_real[k] else "pair",
            structural_fraction=float(frac[k]), shares=tuple(float(s) for s in sh[:, k]),
            electrical=float(elec[k]), structural_participation=float(spart[k]), measure=which,
            ratio_xi_alpha=ratio, phase_xi_alpha_deg=phase, far_field=float(far[k]),
        ))
    out.sort(key=lambda m: -m.eigenvalue.real)
    return out


def eligible_pairs(modes: list[ModeInfo], params: SelectionParams = SelectionParams()) -> list[ModeInfo]:
    """Structural, not flap-dominated pairs with Im lambda > omega_F * frequency_fraction, least
    damped first (the first is the flutter pair)."""
    cand = [m for m in modes if m.type == "pair" and params.is_structural(m) and m.dominant != "flap"]
    if not cand:
        raise ModeSelectionError("no structural pair that is not flap-dominated")
    omega_f = cand[0].eigenvalue.imag
    return [m for m in cand if m.eigenvalue.imag > params.frequency_fraction * omega_f]


def _electrical(modes: list[ModeInfo], params: SelectionParams) -> list[ModeInfo]:
    """The electrical mode (module doc), or none.  Under the 'participation' measure (the flow
    model) the transducer pole hybridises with the flow's real modes near -1/(U* r), which share
    its electrical participation: it is the real mode of largest electrical participation (the
    rule of euler_flow.modes.mode_table), which must reach electrical_min_participation."""
    if modes and modes[0].measure == "participation":
        real = [m for m in modes if m.type == "real"]
        best = max(real, key=lambda m: m.electrical, default=None)
        return [best] if best is not None and best.electrical >= params.electrical_min_participation else []
    return [m for m in sorted(modes, key=lambda m: -m.electrical)[:1] if m.electrical >= params.electrical_min]


def default_basis(aero) -> str:
    """The basis 'auto' names (module doc): 'forced' where the aerodynamic model has far-field states
    (AeroModel.far_field_states: its wake is not truncated, and the modes between the flutter pair
    and the flow's damped modes are the wake line's), else 'paper'."""
    return "paper" if aero.far_field_states() is None else "forced"


def parse_basis(name: str) -> tuple[int, tuple[str, ...]]:
    """(number of eligible pairs, added roles) of a basis name (module doc)."""
    added = {"paper": (), "+flap": ("flap",), "+electrical": ("electrical",), "+lag": ("lag",),
             "+all": ("flap", "electrical", "lag"), "forced": ("forced",), "forced:harmonic": ("forced", "harmonic")}
    if name in added:
        return (1 if "forced" in added[name] else 2), added[name]
    if name.startswith("pairs:"):
        try:
            n = int(name[6:])
        except ValueError:
            n = 0
        if n >= 1:
            return n, ()
    raise InputError(f"unknown basis {name!r}; choose one of {', '.join(BASES)} (N >= 1)")


def select(modes: list[ModeInfo], basis: str = "paper",
           params: SelectionParams = SelectionParams()) -> list[tuple[str, ModeInfo]]:
    """The retained modes of a named basis as (role, mode): roles 'flutter', 'second', 'pair N'
    (N >= 3), 'flap', 'electrical', 'lag' ('forced' is not a mode: basis.with_forced_pair adds it)."""
    n_pairs, added = parse_basis(basis)
    elig = eligible_pairs(modes, params)
    if len(elig) < n_pairs:
        raise FewPairsError(f"basis {basis!r} needs {n_pairs} eligible pairs; the spectrum has {len(elig)}")
    names = ["flutter", "second"] + [f"pair {k}" for k in range(3, n_pairs + 1)]
    out = list(zip(names, elig[:n_pairs]))
    structural = [m for m in modes if params.is_structural(m)]
    pick = {
        "flap": [m for m in structural if m.type == "pair" and m.dominant == "flap"],
        "electrical": _electrical(modes, params),
        "lag": [m for m in structural if m.type == "real" and m.dominant == "plunge"],
    }
    for role in (r for r in added if r in pick):
        if not pick[role]:
            hint = " (for a shift-invert solver, add a shift at the transducer pole)" if role == "electrical" else ""
            raise ModeSelectionError(f"basis {basis!r}: the spectrum has no {role} mode{hint}")
        if any(m.index == pick[role][0].index for _, m in out):
            raise ModeSelectionError(f"basis {basis!r}: the {role} mode is already retained")
        out.append((role, pick[role][0]))
    for role, m in out:
        if m.far_field > params.far_field_max:
            lam = m.eigenvalue
            raise ModeSelectionError(
                f"basis {basis!r}: its {role} mode {lam.real:+.4f}{lam.imag:+.4f}i has {100 * m.far_field:.0f} % of "
                f"its participation in the far field's states, a mode of the boundary, not of the section; the basis "
                f"needs a far field that truncates the wake (--far-field freestream), or take --basis forced "
                f"(docs/rom_method.md, section 2)")
    return out
