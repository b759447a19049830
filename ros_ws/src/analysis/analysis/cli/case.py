"""The case a command computes, made once from its arguments: the section, the transducer and the
aerodynamic model (the one place the command line turns --aero into a model, through
euler_flow.registry), and the record of the case that every JSON output carries."""
from __future__ import annotations

import sys
from dataclasses import dataclass
from functools import cached_property

import aero_struct
from aero_struct import CoupledSystem, InputError, SectionParams, Transducer
from aero_struct.aero_model import AeroModel
from aero_struct.checks import check_ustar
from aero_struct.gust import parse_gust
from euler_flow.registry import case_options, make_aero

from .. import __version__

#: the aerodynamic models a process keeps for its next cases (the oldest goes first)
KEEP_MODELS = 2
_KEPT: dict = {}


def section_of(args) -> SectionParams:
    """The section: the paper's, with --set and --beta applied."""
    values = dict(args.set)
    beta = getattr(args, "beta", None)
    if beta is not None:
        if "beta_alpha" in values and values["beta_alpha"] != beta:
            raise InputError("--beta and --set beta_alpha disagree")
        values["beta_alpha"] = beta
    return SectionParams().with_values(**values)


def steady_progress(iteration: int, residual: float, cfl: float) -> None:
    print(f"  euler steady state: Newton iteration {iteration}, residual {residual:.2e} of the initial, CFL "
          f"{cfl:.3g}", file=sys.stderr, flush=True)


@dataclass
class Case:
    """The section, the transducer (chi and r validated even where the mounting is none), the model's
    name and its case options (defaults filled in), and the model itself, built on first use."""

    args: object
    section: SectionParams
    transducer: Transducer
    model: str
    options: dict

    @classmethod
    def from_args(cls, args) -> "Case":
        options = case_options(args.aero, mach=args.mach, mesh=args.mesh, far_field=args.far_field)
        return cls(args, section_of(args), Transducer(args.mount, args.chi, args.r), args.aero, options)

    @cached_property
    def aero(self) -> AeroModel:
        """The aerodynamic model (a flow model reports its steady-state iterations unless --json),
        kept for the next case of this process with the same section and options (a campaign's
        worker runs many: the flow model's steady state, Jacobian and eigen-analysis references are
        made once)."""
        quiet = getattr(self.args, "json", False)
        key = (self.model, self.section, tuple(sorted(self.options.items())), self.gust)
        if key not in _KEPT:
            _KEPT[key] = make_aero(self.model, self.section, progress=None if quiet else steady_progress,
                                   gust=parse_gust(self.gust), **self.options)
            while len(_KEPT) > KEEP_MODELS:
                _KEPT.pop(next(iter(_KEPT)))
        return _KEPT[key]

    @property
    def gust(self) -> str | None:
        """The command's --gust SPEC (aero_struct.gust), or None."""
        return getattr(self.args, "gust", None)

    @property
    def ustar(self) -> float:
        return check_ustar(self.args.ustar)

    def system_at(self, ustar: float) -> CoupledSystem:
        return CoupledSystem(self.section, self.transducer, self.aero, ustar)

    def system(self) -> CoupledSystem:
        """The coupled system at the command's --ustar."""
        return self.system_at(self.ustar)

    def record(self) -> dict:
        """What a JSON output holds of the case besides its figures."""
        t = self.transducer
        out = {"aero": self.model, "mount": t.mount, "chi": t.chi if t.j is not None else None,
               "r": t.r if t.j is not None else None, "section": self.section.as_dict(), "version": __version__,
               "aero_struct_version": aero_struct.__version__}
        if "ustar" in vars(self.args):  # flutter has none
            out["ustar"] = self.args.ustar
        if self.gust is not None:
            out["gust"] = self.gust
        return {**out, **self.options}

    def label(self) -> str:
        """The case in words, for the text output."""
        t = self.transducer
        return f"{self.model}, U* = {self.args.ustar:g}, {t.mount}, chi {t.chi:g}, r {t.r:g}"
