"""harvester_rom: the nonlinear reduced model of the coupled harvester (no ROS here).

Modules: eigen (biorthonormal right/left eigenvectors, pluggable eigen-solver), selection (mode
classification by structural share and frequency, the named bases), basis (real form, projection
of full-model states), tensors (matrix-free reduced quadratic and cubic tensors), model (the
reduced model, its builder and march), shape (orbit shape: plunge-to-pitch ratio and phase),
harmonic (the first-harmonic cycle of the cubic spring on the full model and on a basis).
"""

import aero_struct  # noqa: F401  first, so that it sets the BLAS threads before numpy loads

__version__ = "0.1.0"

from .basis import Basis, Outputs, make_basis, outputs, project_history
from .eigen import Eigenpairs, eigenpairs
from .harmonic import Harmonic, HarmonicBalanceError
from .model import ReducedModel, RomRun, build_rom
from .selection import BASES, ModeInfo, ModeSelectionError, SelectionParams, classify, select, state_weights
from .shape import OrbitShape, eigenvector_shape, orbit_shape
from .tensors import DifferenceParams, reduced_tensors

__all__ = [
    "BASES", "Basis", "DifferenceParams", "Eigenpairs", "Harmonic", "HarmonicBalanceError",
    "ModeInfo", "ModeSelectionError", "OrbitShape",
    "Outputs", "ReducedModel", "RomRun", "SelectionParams", "build_rom", "classify",
    "eigenpairs", "eigenvector_shape", "make_basis", "orbit_shape", "outputs",
    "project_history", "reduced_tensors", "select", "state_weights",
]
