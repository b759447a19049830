"""Rung 2 (boundary): the far field's characteristic projector against the Euler equations' own waves."""
import numpy as np
import pytest

from euler_flow import farfield
from euler_flow.params import FlowParams


def normal_flux(w, nx, ny, gamma):
    """F(w) . n of the Euler equations in conserved variables (the textbook form, independent of residual.py)."""
    rho, mx, my, E = w
    u, v = mx / rho, my / rho
    p = (gamma - 1.0) * (E - 0.5 * rho * (u * u + v * v))
    U = u * nx + v * ny
    return np.array([rho * U, mx * U + p * nx, my * U + p * ny, (E + p) * U])


@pytest.mark.parametrize("mach", [0.1, 0.5])
def test_projector_passes_each_wave_of_the_moving_face_by_its_selector(mach):
    """P = dw/dV R_p diag(s(lambda)) L_p dV/dw must act on the free stream's waves along the face:
    it commutes with the normal flux Jacobian relative to the moving face, A_n - (x'_f . n) I (exact,
    by complex step of F . n), and its eigenvalues are s(lambda) of that Jacobian's eigenvalues
    lambda = v_n, v_n, v_n + c, v_n - c, with s(l) = (1 + l / sqrt(l^2 + eps^2)) / 2.  A wrong
    entry of L_p or R_p, or the products in the wrong order, breaks both."""
    fp = FlowParams(mach=mach)
    theta = 0.3 + np.linspace(0.0, 2.0 * np.pi, 7, endpoint=False)
    nx, ny = np.cos(theta), np.sin(theta)
    vgn = 0.05 * np.sin(3.0 * theta)  # faces moving along their normals
    P = farfield.projectors(nx, ny, vgn, fp)
    w = np.array(fp.w_inf)
    h = 1e-30
    eps = fp.far_eps * fp.c_inf
    for k in range(theta.size):
        A = np.column_stack([normal_flux(w + 1j * h * e, nx[k], ny[k], fp.gamma).imag / h for e in np.eye(4)])
        A -= vgn[k] * np.eye(4)
        scale = np.abs(P[k]).max() * np.abs(A).max()
        assert np.abs(P[k] @ A - A @ P[k]).max() <= 1e-13 * scale  # round-off of 4 x 4 products
        lam = np.sort(np.linalg.eigvals(A).real)
        vn = nx[k] - vgn[k]  # u_inf . n relative to the face, u_inf = (1, 0)
        assert np.allclose(lam, np.sort([vn, vn, vn + fp.c_inf, vn - fp.c_inf]), rtol=0, atol=1e-12 * fp.c_inf)
        s = np.sort(0.5 * (1.0 + lam / np.sqrt(lam * lam + eps * eps)))
        assert np.allclose(np.sort(np.linalg.eigvals(P[k]).real), s, rtol=0, atol=1e-12)
