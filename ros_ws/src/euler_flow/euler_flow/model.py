"""The Euler flow model behind the aerodynamic-model contract (aero_struct.aero_model.AeroModel).

  w'  = R(w, q, q')                       (residual.py, on the moving mesh of geometry.py)
  f_a = D f_vw(w, q) / (pi mu),  D = diag(1, 1/r_alpha^2, 1/r_delta^2)

with f_vw the virtual-work loads (-F_y, M_ea, M_hinge) in units of rho U^2 b and rho U^2 b^2, so
that f_xi = -C_L/(pi mu), f_alpha = 2 C_M/(pi mu r_alpha^2), f_delta = 2 C_H/(pi mu r_delta^2)
(docs/euler_model.md, Loads; C_L taken as the vertical force, the work conjugate of the plunge).  The
model folds nothing into the structural matrices.  Its equilibrium is the steady flow about the
undeflected section at the model's Mach number, computed once per (mesh, Mach) and cached with
its Jacobian blocks (cache.py).
"""
from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np
import scipy.sparse as sp

from aero_struct.aero_model import AeroModel
from aero_struct.section import SectionParams, normalisation

from . import cache
from .eigen_analysis import FlowEigenAnalysis
from .factors import FactorLibrary
from .farfield import WakeLine
from .geometry import Geometry, MeshMotion
from .jacobian import H_CS, ColouredJacobian, bound_circulation, bound_circulation_w, contour_layer, loads_w
from .linsolve import TunedFactory, coupled_permutation, flow_permutation
from .march import NEWTON_MAX_ITER, NEWTON_RTOL
from .mesh import LEADING_EDGE_X
from .params import FlowParams, MeshParams, MotionParams
from .residual import residual, virtual_work_loads
from .shift_invert import ShiftedFlow, ShiftInvert
from .steady import SteadyOptions, steady_state

VARIABLES = ("rho", "rho_u", "rho_v", "E")


class EulerFlow(AeroModel):
    """Compressible Euler aerodynamics of the section (NACA 0012 O-mesh) at one Mach number.

    ``EulerFlow(section, mach=0.10, mesh='96x32', far_field='wake')``; ``mesh`` is a label
    NIxNJ[:radius=R][:first=H][:far=H] or a MeshParams, ``far_field`` one of params.FAR_FIELDS
    (farfield.py; with ``wake`` the flow state w holds the cells' unknowns, then the wake's), mach
    and far_field taken from ``flow`` where a FlowParams is given.  Of the contract's capabilities:
    ``coupled_factor`` is the tuned sparse LU factory for matrices of the coupled system x = (q, q', w, v) (to pass to
    march_bdf2(..., factor=flow.coupled_factor)) and ``flow_factor`` the same for the flow block
    alone; Newton runs with the march's tolerance (march.NEWTON_RTOL, NEWTON_MAX_ITER) and keeps its
    factorisations in a FactorLibrary; the shifted solves and the eigen-analysis are bordered
    shift-invert solves on one factorisation of the flow block per shift; ``fingerprint`` is the
    cache key of the steady state (mesh, flow, motion, steady-state options).
    """

    linear = False
    has_flow_states = True
    newton_options = {"rtol": NEWTON_RTOL, "max_iter": NEWTON_MAX_ITER}

    def __init__(
        self,
        section: SectionParams,
        mach: float = 0.10,
        mesh: str | MeshParams = "96x32",
        far_field: str = FlowParams.far_field,
        *,
        flow: FlowParams | None = None,
        blend_x: float = 0.1,
        blend_r: float = 1.0,
        steady: SteadyOptions = SteadyOptions(),
        use_cache: bool = True,
        progress=None,
        gust=None,
    ):
        self.section = section
        self.gust = gust  # aero_struct.gust.Gust, or None: the field velocity of geometry()
        self.flow = FlowParams(mach=mach, far_field=far_field) if flow is None else flow
        self.mesh = mesh if isinstance(mesh, MeshParams) else MeshParams.from_label(mesh)
        self.motion = MotionParams(a_h=section.a_h, c_hinge=section.c, blend_x=blend_x, blend_r=blend_r)
        self.mm = MeshMotion(self.mesh, self.motion, self.flow)
        self.ni, self.ncj = self.mesh.ni, self.mesh.ncj
        self.nc = 4 * self.mesh.n_cells  # the cells' unknowns; the wake far field's states follow them
        self.wake = None
        if self.flow.far_field == "wake":  # the wake line starts where the bound circulation's contour crosses it
            self.contour = contour_layer(self.mm.x0)
            self.wake = WakeLine(self.mesh.radius, self.mesh.far_height, float(self.mm.x0[0, self.contour, 0]))
        self.n = self.nc + (self.wake.n if self.wake else 0)
        self.cj = ColouredJacobian(self.ni, self.ncj)
        self.flow_perm = self.flow_permutation()
        split = self.lu_split()  # in w; the coupled x = (q, q', w, v) has six unknowns before w
        self.coupled_factor = TunedFactory(coupled_permutation(self.flow_perm, n_before=6),
                                           split=None if split is None else tuple(6 + k for k in split))
        self.flow_factor = TunedFactory(self.flow_perm, split=split)
        self._scale = np.diag(normalisation(section)) / (math.pi * section.mu)
        self._geom_key = None
        self._geom = None
        self.g0 = self.geometry(np.zeros(3), np.zeros(3))
        self.steady_options = steady
        key = cache.cache_key(asdict(self.mesh), asdict(self.flow), asdict(self.motion), asdict(steady))
        self.fingerprint = key if gust is None else f"{key}+gust:{gust.spec}"
        data = cache.load(key) if use_cache else None
        self.from_cache = data is not None
        if data is None:
            res = steady_state(self.g0, self.flow, self.cj, flow_permutation(self.ni, self.ncj), opts=steady,
                               progress=progress)
            w_s = res.w
            if self.wake:  # every wake value and the mean at the steady circulation
                w_s = np.concatenate([w_s, np.full(self.wake.n, float(bound_circulation(w_s, self.g0, self.contour)))])
            C = self.cj.compressed(w_s[: self.nc], self.g0, self.flow, self._reference(w_s, self.g0))
            Rq, Rqd, fq = self._motion_columns(w_s, np.zeros(3), np.zeros(3))
            data = {"w": w_s, "C": C, "R_q": Rq, "R_qd": Rqd, "f_q": fq, "iterations": np.array(res.iterations)}
            if use_cache:
                cache.save(key, data)
        self.w_s = np.array(data["w"])
        self.steady_iterations = int(data["iterations"])
        Rw0 = self._flow_block(data["C"], self.w_s, self.g0)
        self._blocks0 = self._blocks(self.w_s, Rw0, data["R_q"], data["R_qd"], data["f_q"], self.g0)

    def flow_permutation(self, ordering: str = "metis") -> np.ndarray:
        """The order of the flow unknowns for the tuned LU: the wake far field's states first (their
        inflow split off: lu_split), then the cells by `ordering` (linsolve.ORDERINGS)."""
        return np.concatenate([np.arange(self.nc, self.n), flow_permutation(self.ni, self.ncj, ordering)])

    def lu_split(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(rows, cols) of the flow block's part of rank one that the tuned LU splits off
        (linsolve.SplitLU; docs/euler_model.md, Sparse LU), or None: with the wake far field the
        wake's inflow, e dGamma_B/dw (the wake states driven by the contour's circulation, the
        cells); with the point vortex its circulation term b c^T (the two outer rings, the wall
        ring), where the local stencil does not reach from one to the other (NJc >= 5)."""
        if self.wake is not None:
            return self.nc + np.flatnonzero(self.wake.e), np.arange(self.nc)
        if self.flow.far_field == "vortex" and self.ncj >= 5:
            ids = np.arange(self.mesh.n_cells).reshape(self.ni, self.ncj)
            outer, wall = ids[:, self.ncj - 2:].ravel(), ids[:, 0]
            return (4 * outer[:, None] + np.arange(4)).ravel(), (4 * wall[:, None] + np.arange(4)).ravel()
        return None

    # -- geometry -----------------------------------------------------------------------------
    def geometry(self, q, qd, tau: float | None = None) -> Geometry:
        """Geometry at (q, q'), with the gust at tau where the model has one and tau is given;
        memoised for the last real (q, q', tau)."""
        q, qd = np.asarray(q), np.asarray(qd)
        field = None if self.gust is None or tau is None else self._gust_field(tau)
        if np.iscomplexobj(q) or np.iscomplexobj(qd):
            return self.mm.geometry(q, qd, field)
        key = (q.astype(float).tobytes(), qd.astype(float).tobytes(), None if field is None else float(tau))
        if key != self._geom_key:
            self._geom = self.mm.geometry(q.astype(float), qd.astype(float), field)
            self._geom_key = key
        return self._geom

    def _gust_field(self, tau: float):
        """x -> w_G/U at the nodes at tau: the gust that reached the leading edge (x = -1) at
        tau - (x + 1), convected with the free stream (lengths in b, U = 1 per b per tau)."""
        gust = self.gust
        return lambda x: gust(tau - (np.real(x[..., 0]) - LEADING_EDGE_X))

    @property
    def state_names(self) -> tuple[str, ...]:
        cells = tuple(f"{v}[{i},{j}]" for i in range(self.ni) for j in range(self.ncj) for v in VARIABLES)
        return cells + tuple(f"wake_gamma[{k}]" for k in range(self.n - self.nc))

    # -- contract ------------------------------------------------------------------------------
    def structural_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        z = np.zeros((3, 3))
        return z, z.copy(), z.copy()

    def equilibrium(self) -> np.ndarray:
        return self.w_s.copy()

    def initial_state(self, q0: np.ndarray) -> np.ndarray:
        """The steady flow: the flow model has no initial-condition (Wagner) term."""
        return self.w_s.copy()

    def rhs(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray, tau: float = 0.0) -> np.ndarray:
        g = self.geometry(q, qd, tau)
        if self.wake is None:
            return residual(w, g, self.flow)
        wc = w[..., : self.nc]
        Rc = residual(wc, g, self.flow, self._reference(w, g))
        return np.concatenate([Rc, self.wake.rhs(w[..., self.nc :], bound_circulation(wc, g, self.contour))], axis=-1)

    def loads_vw(self, w: np.ndarray, q: np.ndarray, qd=None) -> np.ndarray:
        """Virtual-work loads (-F_y, M_ea, M_hinge) in rho U^2 b, rho U^2 b^2 (unnormalised)."""
        g = self.geometry(q, np.zeros(3) if qd is None else qd)
        return virtual_work_loads(w[..., : self.nc], g, self.flow)

    def loads(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return self._scale * self.loads_vw(w, q, qd)

    def jacobian_blocks(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray) -> dict:
        """R_w (CSR), R_q, R_qd (dense n x 3), f_w (CSR 3 x n), f_q, f_qd (3 x 3), exact."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        if not q.any() and not qd.any() and np.array_equal(w, self.w_s):
            return dict(self._blocks0)
        g = self.geometry(q, qd)
        Rw = self._flow_block(self.cj.compressed(w[: self.nc], g, self.flow, self._reference(w, g)), w, g)
        Rq, Rqd, fq = self._motion_columns(w, q, qd)
        return self._blocks(w, Rw, Rq, Rqd, fq, g)

    def motion_blocks(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray) -> dict:
        """jacobian_blocks less R_w, without the coloured Jacobian: six complex-step residuals."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        Rq, Rqd, fq = self._motion_columns(w, q, qd)
        blocks = self._blocks(w, None, Rq, Rqd, fq, self.geometry(q, qd))
        del blocks["R_w"]
        return blocks

    def steady_load_slopes(self) -> np.ndarray:
        """d f_vw/dalpha at alpha = 0 of the steady flow (unnormalised loads, per rad), by linearisation
        about w_s: R_w dw/dalpha = -dR/dalpha, d f_vw/dalpha = df_vw/dw dw/dalpha + df_vw/dalpha.  The lift
        slope dC_L/dalpha is -[0] (C_L = F_y / (rho U^2 b), the vertical force, the lift at alpha = 0)."""
        b = self._blocks0
        dw = self.flow_factor(b["R_w"].tocsc()).solve(-b["R_q"][:, 1])
        return (b["f_w"] @ dw + b["f_q"][:, 1]) / self._scale

    def factor_library(self, capacity: int = 16) -> FactorLibrary:
        """Factorisations cost about 60 solves on 96x32 and a limit cycle revisits its states."""
        return FactorLibrary(capacity)

    def shifted_solver(self, system, sigma: complex) -> ShiftInvert:
        """The bordered solves (A - sigma I)^-1 b (.solve) and (A - sigma I)^-H b (.solve_h) on one
        complex factorisation of R_w - sigma I."""
        return ShiftInvert(system, ShiftedFlow(self, sigma))

    def eigen_analysis(self) -> FlowEigenAnalysis:
        return FlowEigenAnalysis(self)

    def far_field_states(self) -> np.ndarray | None:
        """The wake far field's circulation values and mean (the last states of w), or None."""
        return None if self.wake is None else np.arange(self.nc, self.n)

    # -- helpers -------------------------------------------------------------------------------
    def _reference(self, w, g):
        """The wake far field's reference state of w's wake states; None (w's own) otherwise."""
        return None if self.wake is None else self.wake.reference(w[..., self.nc :], g, self.flow)

    def _flow_block(self, C, w, g) -> sp.csr_matrix:
        """R_w from the compressed columns C of the cells (jacobian.py) at (w, g).  With the wake far
        field: [[R_cc, dR_c/dg], [e dGamma/dw, D]], R_cc with the reference held, dR_c/dg through the
        reference (its derivative in each wake state by complex step), the wake's inflow Gamma(w)."""
        wc = w[: self.nc]
        if self.wake is None:
            return self.cj.assemble(C, wc, g, self.flow)
        nw = self.wake.n
        gw = w[self.nc :] + (1j * H_CS) * np.eye(nw)
        dref = (self.wake.reference(gw, g, self.flow).imag / H_CS).transpose(2, 0, 1)  # (NI, 4, N)
        inflow = sp.csr_matrix(self.wake.e[:, None]) @ bound_circulation_w(wc, g, self.contour)
        return sp.bmat([[self.cj.local(C), self.cj.reference_columns(C, dref)],
                        [inflow, sp.csr_matrix(self.wake.D)]], format="csr")

    def _motion_columns(self, w, q, qd):
        """dR/dq, dR/dq' (n x 3) and the unnormalised df_vw/dq (3 x 3) by complex step."""
        Rq, Rqd, fq = np.empty((self.n, 3)), np.empty((self.n, 3)), np.empty((3, 3))
        for k in range(3):
            e = np.zeros(3)
            e[k] = H_CS
            Rq[:, k] = self.rhs(w, q + 1j * e, qd).imag / H_CS
            fq[:, k] = self.loads_vw(w, q + 1j * e, qd).imag / H_CS
            Rqd[:, k] = self.rhs(w, q, qd + 1j * e).imag / H_CS
        return Rq, Rqd, fq

    def _blocks(self, w, Rw, Rq, Rqd, fq, g):
        S = sp.diags(self._scale)
        return {
            "R_w": Rw,
            "R_q": Rq,
            "R_qd": Rqd,
            "f_w": sp.hstack([S @ loads_w(w[: self.nc], g, self.flow), sp.csr_matrix((3, self.n - self.nc))],
                             format="csr"),
            "f_q": self._scale[:, None] * fq,
            "f_qd": np.zeros((3, 3)),
        }
