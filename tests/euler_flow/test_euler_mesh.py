"""Rung 2 (geometry): the O-mesh, metric closure, the GCL and freestream preservation."""
import numpy as np
import pytest

from aero_struct.checks import InputError
from euler_flow import mesh as msh
from euler_flow.geometry import MeshMotion
from euler_flow.params import FlowParams, MeshParams, MotionParams
from euler_flow.residual import residual

FP = FlowParams(mach=0.10, far_field="freestream")  # the interior's tests: the free stream outside
MOTIONS = {
    "fixed": (np.zeros(3), np.zeros(3)),
    "rigid": (np.array([0.3, 0.08, 0.0]), np.array([0.05, -0.02, 0.0])),
    "flap": (np.array([0.3, 0.08, 0.1]), np.array([0.05, -0.02, 0.4])),
}


def test_label_convention():
    mp = MeshParams.from_label("96x32")
    assert (mp.ni, mp.nj, mp.ncj) == (96, 32, 31)
    # the paper's n = 6 + 4 n_c + 1 = 11 911 on 96x32 (NJ node rings = NJ - 1 cell layers)
    assert 6 + 4 * mp.n_cells + 1 == 11911
    assert MeshParams.from_label("64x24").n_cells == 64 * 23
    # the far-field cell height: square by default (2 pi R / NI), or set by the label's :far=H
    assert mp.far_height == pytest.approx(2.0 * np.pi * 40.0 / 96) and mp.label == "96x32"
    deep = MeshParams.from_label("96x32:far=9.11")
    assert deep.far_height == 9.11 and deep.label == "96x32:far=9.11" and MeshParams.from_label(deep.label) == deep
    # the radius and the wall spacing, in any order; the label names what differs from the defaults
    far = MeshParams.from_label("96x44:first=0.0032:radius=320")
    assert (far.radius, far.first_height, far.far_height) == (320.0, 0.0032, pytest.approx(2.0 * np.pi * 320 / 96))
    assert far.label == "96x44:radius=320:first=0.0032" and MeshParams.from_label(far.label) == far
    assert MeshParams.from_label("96x32:first=0.0032").label == "96x32"  # 0.1024 / 32 is the default
    x = msh.o_mesh_nodes(far)
    assert np.hypot(*x[:, -1].T) == pytest.approx(320.0)
    assert np.hypot(*(x[:, 1] - x[:, 0]).T).min() == pytest.approx(0.0032, rel=0.05)


@pytest.mark.parametrize("label, message", [
    ("96x32:radius=1", "radius must exceed the chord"),
    ("96x32:radius=big", "radius= must be a number"),
    ("96x32:first=0", "first_height"),
    ("96x32:radius=80:radius=90", "given twice"),
    ("96x32:size=3", "must be one of radius=, first=, far="),
    ("96x32:radius", "must be one of"),
])
def test_label_refusals(label, message):
    with pytest.raises(InputError, match=message):
        MeshParams.from_label(label)


@pytest.mark.parametrize("label", ["16x6", "32x10", "96x32", "128x48"])
def test_metric_closure_and_positive_areas(label):
    x = msh.o_mesh_nodes(MeshParams.from_label(label))
    Six, Siy, Sjx, Sjy = msh.face_normals(x)
    smax = max(np.abs(Six).max(), np.abs(Sjx).max(), np.abs(Siy).max(), np.abs(Sjy).max())
    # sum of outward face vectors telescopes to zero: only round-off of the node coordinates (<= 40)
    assert np.abs(msh.metric_closure(x)).max() < 40 * 1e-15 * 4
    assert np.abs(msh.metric_closure(x)).max() < 1e-12 * smax
    assert msh.cell_areas(x).min() > 0.0
    # far-field radius 20 chords
    assert np.allclose(np.hypot(x[:, -1, 0], x[:, -1, 1]), 40.0)


@pytest.mark.parametrize("label", ["16x6", "64x24", "96x32", "192x64"])
def test_radial_distribution_meets_both_end_heights(label):
    """The two-sided stretching takes the first interval R s_1 = first_height at the wall and the last
    R (1 - s_{NJ-2}) = far_height (default 2 pi R / NI: square cells at the far field), to round-off."""
    mp = MeshParams.from_label(label)
    s = msh.two_sided_stretching(mp.nj - 1, mp.first_height / mp.radius, mp.far_height / mp.radius)
    assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) > 0.0)
    assert mp.radius * s[1] == pytest.approx(mp.first_height, rel=1e-12)
    assert mp.radius * (1.0 - s[-2]) == pytest.approx(2.0 * np.pi * mp.radius / mp.ni, rel=1e-12)


def test_radial_distribution_rejects_unreachable_heights():
    with pytest.raises(InputError, match="far_height"):
        MeshParams(ni=96, nj=32, far_height=600.0)
    with pytest.raises(InputError, match="finer than a uniform spacing"):
        msh.two_sided_stretching(10, 0.2, 0.2)


def test_closed_trailing_edge_and_thickness():
    mp = MeshParams.from_label("128x48")
    x = msh.o_mesh_nodes(mp)[:, 0]
    assert x[0, 0] == pytest.approx(1.0) and x[0, 1] == 0.0
    # NACA 0012: maximum thickness 12 % of the chord (2 b) near 30 % chord
    assert 2 * np.abs(x[:, 1]).max() / 2.0 == pytest.approx(0.12, rel=0.01)


@pytest.mark.parametrize("case", ["rigid", "flap"])
def test_gcl_area_rate_equals_exact_derivative(case):
    """dV/dtau from the swept face fluxes equals d/dtau V(x(q + tau q')) (complex step)."""
    mm = MeshMotion(MeshParams.from_label("32x10"), MotionParams(), FP)
    q, qd = MOTIONS[case]
    g = mm.geometry(q, qd)
    h = 1e-30
    x, _ = mm.nodes(q + 1j * h * qd)
    dV = msh.cell_areas(x).imag / h
    # relative area rates agree to round-off (the swept-flux sum is the exact derivative)
    assert (np.abs(g.Vdot - dV) / g.V).max() < 1e-13
    if case == "flap":
        assert (np.abs(dV) / g.V).max() > 1e-2  # the flap deformation does change the areas
    else:
        assert (np.abs(dV) / g.V).max() < 1e-13  # rigid motion keeps every area


def _freestream_residual(label, case):
    mp = MeshParams.from_label(label)
    mm = MeshMotion(mp, MotionParams(), FP)
    g = mm.geometry(*MOTIONS[case])
    w = np.tile(np.array(FP.w_inf), mp.n_cells)
    R = residual(w, g, FP).reshape(mp.ni, mp.ncj, 4)
    # flux scale of a cell: p_inf |S| per unit area
    scale = FP.p_inf * np.hypot(g.Sjx[:, 1:], g.Sjy[:, 1:]) / g.V
    return np.abs(R).max(axis=-1) / scale


@pytest.mark.parametrize("label", ["16x6", "32x10", "96x32"])
@pytest.mark.parametrize("case", ["fixed", "rigid", "flap"])
def test_freestream_preserved(label, case):
    """A uniform flow is an exact solution away from the wall, whatever the mesh motion (GCL).

    Cells j >= 2 do not see the wall ghosts (stencil radius 2); their residual is round-off of
    the flux scale.  The far-field cells are included (the characteristic ghost is w_inf).
    """
    r = _freestream_residual(label, case)
    assert r[:, 2:].max() < 1e-13
    # the wall does deflect a uniform flow: the first layer is far from zero
    assert r[:, 0].max() > 1e-4
