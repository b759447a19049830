"""Compressible 2D Euler flow model of the pitch-plunge-flap harvester (ROS-free core).

Modules: params (frozen parameter dataclasses, mesh label convention), mesh (O-mesh, metrics),
motion (rigid + flap mesh motion), geometry (moving-mesh metrics, GCL, far-field projectors),
residual (smooth-JST residual, loads), jacobian (coloured complex step), linsolve (nested
dissection + tuned SuperLU), steady (pseudo-transient Newton), cache, model (EulerFlow).
"""
import aero_struct  # noqa: F401  first, so that it sets the BLAS threads before numpy loads

from .model import EulerFlow
from .params import FlowParams, MeshParams, MotionParams

__all__ = ["EulerFlow", "FlowParams", "MeshParams", "MotionParams"]
