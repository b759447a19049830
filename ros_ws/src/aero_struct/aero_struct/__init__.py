"""aero_struct: the pitch-plunge-flap section, its piezoelectric transducer, strip-theory
aerodynamics, the coupled full model, its stability and its time marching (no ROS here)."""

__version__ = "0.1.0"

from .coupled import ALPHA0, CoupledSystem
from .params import InputError, SectionParams
from .strip import StripTheory
from .transducer import MOUNTS, Transducer

__all__ = ["ALPHA0", "CoupledSystem", "InputError", "MOUNTS", "SectionParams", "StripTheory", "Transducer"]
