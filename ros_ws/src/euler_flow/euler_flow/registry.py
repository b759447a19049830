"""The aerodynamic models available to the command line and to flow_node, by name."""
from __future__ import annotations

from aero_struct import InputError, SectionParams, StripTheory

AERO_MODELS = ("strip",)


def make_aero(name: str, section: SectionParams):
    """The aerodynamic model called `name` for this section."""
    if name == "strip":
        return StripTheory(section)
    raise InputError(f"unknown aerodynamic model {name!r}; choose one of {', '.join(AERO_MODELS)}")
