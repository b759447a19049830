"""harvester_rom: the nonlinear reduced model of the coupled harvester (no ROS here).

Modules: eigen (biorthonormal right/left eigenvectors, pluggable eigen-solver), selection (mode
classification by structural share and frequency, the named bases), basis (real form, projection
of full-model states), tensors (matrix-free reduced quadratic and cubic tensors), model (the
reduced model, its builder and march), shape (orbit shape: plunge-to-pitch ratio and phase),
harmonic (the first-harmonic cycle of the cubic spring on the full model and on a basis).
"""

import aero_struct  # noqa: F401  first, so that it sets the BLAS threads before numpy loads

__version__ = "0.1.0"

#: the package's names and the module of each, imported on first use (PEP 562 __getattr__): the
#: command line and the nodes that do not build a reduced model need not import its modules (the
#: compiled marches' numba, scipy's optimisers), about 0.7 s of every command's start
_NAMES = {
    "basis": ("Basis", "Outputs", "make_basis", "outputs", "project_history"),
    "eigen": ("Eigenpairs", "eigenpairs"),
    "harmonic": ("Harmonic", "HarmonicBalanceError"),
    "model": ("ReducedModel", "RomRun", "build_rom"),
    "selection": ("BASES", "ModeInfo", "ModeSelectionError", "SelectionParams", "classify", "select", "state_weights"),
    "shape": ("OrbitShape", "eigenvector_shape", "orbit_shape"),
    "tensors": ("DifferenceParams", "reduced_tensors"),
}
_MODULE_OF = {name: module for module, names in _NAMES.items() for name in names}


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib import import_module

    return getattr(import_module(f".{module}", __name__), name)


__all__ = sorted(_MODULE_OF)
