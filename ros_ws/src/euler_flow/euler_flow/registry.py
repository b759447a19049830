"""The aerodynamic models available to the command line and to the nodes, by name: the one place
where a name becomes a model.

  make_aero("strip", section)                                   strip theory (no options)
  make_aero(name, section, gust=aero_struct.gust.parse_gust("1-cos:amp=0.01,length=20"))   driven by a gust
  make_aero("euler", section, mach=0.10, mesh="96x32", far_field="wake", ...)   the Euler flow model

Options of "euler" are those of EulerFlow (mach, mesh, far_field, flow, blend_x, blend_r, steady,
use_cache); its steady state and Jacobian per (mesh, Mach) come from the on-disk cache (cache.py)
when present and are written to it otherwise.  `progress` (iteration, residual, CFL) -> None
receives the steady-state iterations of a model that computes one (strip theory has none).
Everything else a caller needs of a model is in the contract, aero_struct.aero_model.AeroModel.
"""
from __future__ import annotations

from aero_struct import InputError, SectionParams, StripTheory
from aero_struct.aero_model import AeroModel

AERO_MODELS = ("strip", "euler")
#: The options that define a case of each model, with their defaults (the paper's comparison Mach
#: number and mesh for the flow model); what a result records beside its figures.
CASE_OPTIONS = {"strip": {}, "euler": {"mach": 0.10, "mesh": "96x32", "far_field": "wake"}}
EULER_OPTIONS = ("mach", "mesh", "far_field", "flow", "blend_x", "blend_r", "steady", "use_cache")


def case_options(name: str, **given) -> dict:
    """The case options of model `name` with the defaults filled in (given as None: unset); an
    option the model does not take is refused."""
    check_name(name)
    given = {k: v for k, v in given.items() if v is not None}
    unknown = sorted(set(given) - set(CASE_OPTIONS[name]))
    if unknown:
        if name == "strip":
            raise InputError(f"strip theory takes no options, got {', '.join(unknown)}")
        raise InputError(f"unknown option {unknown[0]!r} of the {name} model; known: {', '.join(CASE_OPTIONS[name])}")
    return {**CASE_OPTIONS[name], **given}


def check_name(name: str) -> str:
    if name not in AERO_MODELS:
        raise InputError(f"unknown aerodynamic model {name!r}; choose one of {', '.join(AERO_MODELS)}")
    return name


def make_aero(name: str, section: SectionParams, progress=None, gust=None, **options) -> AeroModel:
    """The aerodynamic model called `name` for this section (options given as None are unset),
    driven by `gust` (aero_struct.gust.Gust, or None)."""
    options = {k: v for k, v in options.items() if v is not None}
    if name == "strip":
        case_options(name, **options)  # it takes none
        return StripTheory(section, gust=gust)
    check_name(name)
    unknown = sorted(set(options) - set(EULER_OPTIONS))
    if unknown:
        raise InputError(f"unknown option {unknown[0]!r} of the euler model; known: {', '.join(EULER_OPTIONS)}")
    from .model import EulerFlow

    return EulerFlow(section, **{**CASE_OPTIONS["euler"], **options}, progress=progress, gust=gust)
