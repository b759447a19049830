"""The finite-volume geometry of the moving mesh at one (q, q'): metrics, grid fluxes, GCL,
wall data and the far-field projectors.  Everything is analytic in (q, q') (complex-safe).

Grid velocity of a face: the mean of its two node velocities x' = sum_k dx/dq_k q_k', and the
face grid flux vS = x'_f . S.  For straight edges this is exactly the rate at which the face
sweeps area, so the cell area rate is (geometric conservation law, semi-discrete and exact)

  dV/dtau = sum over the outward faces of vS = vSi[i+1] - vSi[i] + vSj[j+1] - vSj[j].

The residual uses this sum, so a uniform flow is preserved to round-off under any motion.

Far field: the face normals and grid velocities give the projectors of the characteristic
condition, and the face midpoints their position about the moving quarter chord (farfield.py).

Wall: unit normal n into the fluid, face velocity x'_f, and the virtual displacements
g_k = S_f . dx_f/dq_k of the generalised loads (loads.py).

Gust, by the field-velocity method (Parameswaran and Baeder 1997; Zaide and Raveh 2006; SU2's
gust option): the gust's vertical velocity w_G at each node (per U) is subtracted from the grid
velocity in every face flux, at the wall and in the far field's characteristic selection, so the
flow sees the air move up by w_G relative to the mesh.  The area rate Vdot is the sum of these
face fluxes, so a uniform flow stays uniform under any gust field (for a gust that varies in x
alone the sum of its face fluxes is the discretisation error of a divergence-free field, which
this cancels).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import farfield
from . import mesh as msh
from .motion import flap_weight, node_motion, rigid_point
from .params import FlowParams, MeshParams, MotionParams


@dataclass(frozen=True)
class Geometry:
    Six: np.ndarray  # (NI+1, NJc) i-face vectors along +i
    Siy: np.ndarray
    Sjx: np.ndarray  # (NI, NJ) j-face vectors along +j (j = 0 wall, NJ-1 far field)
    Sjy: np.ndarray
    vSi: np.ndarray  # grid fluxes x'_f . S on the i- and j-faces
    vSj: np.ndarray
    V: np.ndarray  # (NI, NJc) cell areas
    Vdot: np.ndarray  # (NI, NJc) dV/dtau = sum of the outward grid fluxes (GCL)
    wall_n: tuple  # unit normal (n_x, n_y), each (NI, 1)
    wall_v: tuple  # face velocity (v_x, v_y), each (NI, 1)
    wall_g: np.ndarray  # (3, NI): S_f . dx_f/dq_k
    wall_Sy: np.ndarray  # (NI,) S_y of the wall faces (the vertical force, the circulation)
    far_P: np.ndarray  # (NI, 4, 4) far-field projectors
    far_x: tuple  # (x, y), each (NI,): far-field face midpoints
    vortex_x: tuple  # (x, y): the quarter chord of the moving section, where the bound vortex sits


class MeshMotion:
    """The reference O-mesh, the flap weight and the geometry at any (q, q')."""

    def __init__(self, mesh: MeshParams, motion: MotionParams, flow: FlowParams):
        self.mesh = mesh
        self.motion = motion
        self.flow = flow
        self.x0 = msh.o_mesh_nodes(mesh)
        self.weight = flap_weight(self.x0, motion)

    def nodes(self, q) -> tuple[np.ndarray, np.ndarray]:
        return node_motion(self.x0, self.weight, self.motion, q)

    def geometry(self, q, qd, gust=None) -> Geometry:
        """The geometry at (q, q'); gust: x (NI, NJ, 2) -> w_G/U at the nodes (field velocity), or None."""
        q = np.asarray(q)
        qd = np.asarray(qd)
        x, dx = self.nodes(q)
        xdot = np.tensordot(qd, dx, axes=(0, 0))  # (NI, NJ, 2)
        Six, Siy, Sjx, Sjy = msh.face_normals(x)
        vi, vj = msh.face_average(xdot)
        vSi = vi[..., 0] * Six + vi[..., 1] * Siy
        vSj = vj[..., 0] * Sjx + vj[..., 1] * Sjy
        V = msh.cell_areas(x)
        if gust is not None:  # the field velocity: the air's w_G less in every grid velocity
            gi, gj = msh.face_average(gust(x)[..., None])
            vSi, vSj = vSi - gi[..., 0] * Siy, vSj - gj[..., 0] * Sjy
            vj = vj - np.stack([np.zeros_like(gj[..., 0]), gj[..., 0]], axis=-1)
        Vdot = vSi[1:] - vSi[:-1] + vSj[:, 1:] - vSj[:, :-1]
        # wall (j = 0) and far field (j = NJ - 1)
        Sw = np.sqrt(Sjx[:, 0] ** 2 + Sjy[:, 0] ** 2)
        wall_n = ((Sjx[:, 0] / Sw)[:, None], (Sjy[:, 0] / Sw)[:, None])
        wall_v = (vj[:, 0, 0][:, None], vj[:, 0, 1][:, None])
        dxp = msh.periodic_i(np.moveaxis(dx[:, :, 0, :], 0, 1))  # (NI+1, 3, 2) wall nodes
        dxf = 0.5 * (dxp[1:] + dxp[:-1])  # (NI, 3, 2) at the wall face midpoints
        wall_g = (dxf[..., 0] * Sjx[:, 0:1] + dxf[..., 1] * Sjy[:, 0:1]).T
        Sf = np.sqrt(Sjx[:, -1] ** 2 + Sjy[:, -1] ** 2)
        nfx, nfy = Sjx[:, -1] / Sf, Sjy[:, -1] / Sf
        vgn = vj[:, -1, 0] * nfx + vj[:, -1, 1] * nfy
        far_P = farfield.projectors(nfx, nfy, vgn, self.flow)
        xv = rigid_point(farfield.QUARTER_CHORD, self.motion, q)
        xp = msh.periodic_i(x[:, -1, :])
        far_x = (0.5 * (xp[1:, 0] + xp[:-1, 0]), 0.5 * (xp[1:, 1] + xp[:-1, 1]))
        return Geometry(Six, Siy, Sjx, Sjy, vSi, vSj, V, Vdot, wall_n, wall_v, wall_g, Sjy[:, 0], far_P, far_x, xv)
