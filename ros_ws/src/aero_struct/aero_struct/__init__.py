"""aero_struct: the pitch-plunge-flap section, its piezoelectric transducer, strip-theory
aerodynamics, the coupled full model, its stability and its time marching (no ROS here)."""

__version__ = "0.1.0"

import os

# One BLAS thread: the hot paths are sparse triangular solves and small dense products, where
# OpenBLAS's spinning worker threads only compete for the cores (measured on 96x32, 2 cores: an
# Arnoldi solve 25 ms against 45 ms).  It takes effect when aero_struct is imported before numpy,
# as every entry point, package and benchmark of aeroharvest does; scripts/*.sh also export it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from .checks import InputError
from .coupled import ALPHA0, CoupledSystem
from .section import MOUNTS, SectionParams, Transducer
from .strip import StripTheory

__all__ = ["ALPHA0", "CoupledSystem", "InputError", "MOUNTS", "SectionParams", "StripTheory", "Transducer"]
