"""Compressible 2D Euler flow model of the pitch-plunge-flap harvester (ROS-free core).

Modules: params (frozen parameter dataclasses, mesh label convention), mesh (O-mesh, metrics),
motion (rigid + flap mesh motion), geometry (moving-mesh metrics, GCL, far-field projectors),
residual (smooth-JST residual, loads), jacobian (coloured complex step), linsolve (nested
dissection + tuned SuperLU), factors (Newton's factorisations kept and matched to the motion),
steady (pseudo-transient Newton), cache, model (EulerFlow, the aerodynamic-model contract), march
(BDF2 with progress and checkpoints), shift_invert (bordered shift-invert solves), spectrum
(shift-invert Arnoldi), flutter (the flutter search), modes (the mode table), eigen_analysis (the
contract's eigen-analysis), registry (the models by name).
"""
import aero_struct  # noqa: F401  first, so that it sets the BLAS threads before numpy loads

from .params import FlowParams, MeshParams, MotionParams

__all__ = ["EulerFlow", "FlowParams", "MeshParams", "MotionParams"]


def __getattr__(name: str):
    """EulerFlow on first use (PEP 562): the model's modules (numba, the residual, the sparse LU)
    take about a second to import, which flow_node on strip theory, a node of this package, and the
    command line's strip-theory cases need not pay."""
    if name == "EulerFlow":
        from .model import EulerFlow

        return EulerFlow
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
