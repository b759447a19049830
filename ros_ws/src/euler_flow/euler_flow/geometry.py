"""The finite-volume geometry of the moving mesh at one (q, q'): metrics, grid fluxes, GCL,
wall data and the far-field projectors.  Everything is analytic in (q, q') (complex-safe).

Grid velocity of a face: the mean of its two node velocities x' = sum_k dx/dq_k q_k', and the
face grid flux vS = x'_f . S.  For straight edges this is exactly the rate at which the face
sweeps area, so the cell area rate is (geometric conservation law, semi-discrete and exact)

  dV/dtau = sum over the outward faces of vS = vSi[i+1] - vSi[i] + vSj[j+1] - vSj[j].

The residual uses this sum, so a uniform flow is preserved to round-off under any motion.

Far field (docs/euler_model.md): linear characteristic condition about the
freestream, w_g = w_inf + P (w_int - w_inf), with per face
  P = (dw/dV) R_p diag(s(lambda_k)) L_p (dV/dw)   at w_inf,
  lambda = (v_n, v_n, v_n + c, v_n - c),  v_n = u_inf . n - x'_f . n  (relative to the face),
  s(l) = (1 + l / sqrt(l^2 + eps^2)) / 2  (smooth selector of the outgoing waves, eps = far_eps c),
in primitive variables V = (rho, u, v, p) with the characteristic rows
  L_p = [(1, 0, 0, -1/c^2), (0, -n_y, n_x, 0), (0, n_x, n_y, 1/(rho c)), (0, -n_x, -n_y, 1/(rho c))]
and R_p = L_p^-1 (columns (1,0,0,0), (0,-n_y,n_x,0), (rho/2c, n_x/2, n_y/2, rho c/2),
(rho/2c, -n_x/2, -n_y/2, rho c/2)).

Wall: unit normal n into the fluid, face velocity x'_f, and the virtual displacements
g_k = S_f . dx_f/dq_k of the generalised loads (loads.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import mesh as msh
from .motion import flap_weight, node_motion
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
    far_P: np.ndarray  # (NI, 4, 4) far-field projectors


def farfield_projectors(nx, ny, vgn, fp: FlowParams) -> np.ndarray:
    """P (NI, 4, 4) of the linear characteristic far field (equation in the module docstring)."""
    g = fp.gamma
    rho, u, v, c = 1.0, 1.0, 0.0, fp.c_inf
    q2 = u * u + v * v
    dwdV = np.array([[1, 0, 0, 0], [u, rho, 0, 0], [v, 0, rho, 0], [0.5 * q2, rho * u, rho * v, 1 / (g - 1)]], float)
    dVdw = np.array(
        [[1, 0, 0, 0], [-u / rho, 1 / rho, 0, 0], [-v / rho, 0, 1 / rho, 0],
         [(g - 1) * 0.5 * q2, -(g - 1) * u, -(g - 1) * v, g - 1]],
        float,
    )
    nf = nx.shape[0]
    dtype = np.result_type(nx, ny, vgn, float)
    z, o = np.zeros(nf, dtype), np.ones(nf, dtype)
    L = np.stack(
        [
            np.stack([o, z, z, -o / c**2], -1),
            np.stack([z, -ny, nx, z], -1),
            np.stack([z, nx, ny, o / (rho * c)], -1),
            np.stack([z, -nx, -ny, o / (rho * c)], -1),
        ],
        1,
    )  # (nf, 4 waves, 4 prims)
    Rp = np.stack(
        [
            np.stack([o, z, z, z], -1),
            np.stack([z, -ny, nx, z], -1),
            np.stack([o * rho / (2 * c), nx / 2, ny / 2, o * rho * c / 2], -1),
            np.stack([o * rho / (2 * c), -nx / 2, -ny / 2, o * rho * c / 2], -1),
        ],
        2,
    )  # (nf, 4 prims, 4 waves)
    vn = u * nx + v * ny - vgn
    lam = np.stack([vn, vn, vn + c, vn - c], -1)
    eps = fp.far_eps * c
    s = 0.5 * (1.0 + lam / np.sqrt(lam * lam + eps * eps))
    Pp = np.einsum("fpk,fk,fkq->fpq", Rp, s, L)
    return np.einsum("ap,fpq,qb->fab", dwdV, Pp, dVdw)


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

    def geometry(self, q, qd) -> Geometry:
        q = np.asarray(q)
        qd = np.asarray(qd)
        x, dx = self.nodes(q)
        xdot = np.tensordot(qd, dx, axes=(0, 0))  # (NI, NJ, 2)
        Six, Siy, Sjx, Sjy = msh.face_normals(x)
        vi, vj = msh.face_average(xdot)
        vSi = vi[..., 0] * Six + vi[..., 1] * Siy
        vSj = vj[..., 0] * Sjx + vj[..., 1] * Sjy
        V = msh.cell_areas(x)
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
        far_P = farfield_projectors(nfx, nfy, vgn, self.flow)
        return Geometry(Six, Siy, Sjx, Sjy, vSi, vSj, V, Vdot, wall_n, wall_v, wall_g, far_P)
