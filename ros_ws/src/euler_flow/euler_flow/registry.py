"""The aerodynamic models available to the command line and to flow_node, by name.

  make_aero("strip", section)                                   strip theory (no options)
  make_aero("euler", section, mach=0.10, mesh="96x32", ...)     the Euler flow model

Options of "euler" are those of EulerFlow (mach, mesh, flow, blend_x, blend_r, steady,
use_cache, progress); its steady state and Jacobian per (mesh, Mach) come from the on-disk
cache (cache.py) when present and are written to it otherwise.
"""
from __future__ import annotations

from aero_struct import InputError, SectionParams, StripTheory

AERO_MODELS = ("strip", "euler")
#: defaults of the flow model (the paper's comparison Mach number and mesh)
EULER_DEFAULTS = {"mach": 0.10, "mesh": "96x32"}
EULER_OPTIONS = ("mach", "mesh", "flow", "blend_x", "blend_r", "steady", "use_cache", "progress")


def make_aero(name: str, section: SectionParams, **options):
    """The aerodynamic model called `name` for this section (options given as None are unset)."""
    options = {k: v for k, v in options.items() if v is not None}
    if name == "strip":
        if options:
            raise InputError(f"strip theory takes no options, got {', '.join(sorted(options))}")
        return StripTheory(section)
    if name == "euler":
        unknown = sorted(set(options) - set(EULER_OPTIONS))
        if unknown:
            raise InputError(f"unknown option {unknown[0]!r} of the euler model; known: {', '.join(EULER_OPTIONS)}")
        from .model import EulerFlow

        opts = {**EULER_DEFAULTS, **options}
        return EulerFlow(section, **opts)
    raise InputError(f"unknown aerodynamic model {name!r}; choose one of {', '.join(AERO_MODELS)}")
