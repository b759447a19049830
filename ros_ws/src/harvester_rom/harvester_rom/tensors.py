"""The reduced quadratic and cubic tensors, matrix-free, by central directional differences of
F (paper Eq. (taylor); docs/rom_method.md, section 4).  Nothing of second or third order is assembled in
the full space: only residual evaluations F(x_e + s u) along combinations u of the basis columns,
each projected at once with W.

With F(x_e + u) = F(x_e) + A u + (1/2) B(u, u) + (1/6) C(u, u, u) + O(|u|^4), each direction u
is scaled to unit norm, u_hat = u / |u|, and the result rescaled by |u|^2 or |u|^3.  The tensors
are fully symmetric; their off-diagonal entries come from polarisation (see the functions).
The reduced tensors on the basis (V, W) are

    B_r[:, j, k] = W B(V_j, V_k),      C_r[:, j, k, l] = W C(V_j, V_k, V_l).
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations, permutations
from typing import Callable

import numpy as np

#: What the reduced cubic holds: "residual", the directional differences of F (the paper's method),
#: or "spring", the cubic pitch spring's part alone (B_r = 0), which separates what the flow's own
#: cubic terms do to the reduced march from what the basis does.
CUBICS = ("residual", "spring")


@dataclass(frozen=True)
class DifferenceParams:
    """Steps of the second and third differences along unit directions (docs/rom_method.md: any step
    from 1e-5 to 1e-1 changes no printed digit of the strip-theory cycle)."""

    h2: float = 1e-3
    h3: float = 1e-2


class Projected:
    """W F(x_e + x) for the projection of residual evaluations (F itself with W None); counts them."""

    def __init__(self, F: Callable[[np.ndarray], np.ndarray], x_eq: np.ndarray, W: np.ndarray | None):
        self.F, self.x_eq, self.W = F, x_eq, W
        self.evaluations = 0
        self.at_eq = self(np.zeros_like(x_eq))

    def __call__(self, u: np.ndarray) -> np.ndarray:
        self.evaluations += 1
        f = self.F(self.x_eq + u)
        return f if self.W is None else self.W @ f

    def out(self, U: np.ndarray) -> np.ndarray:
        """Room for one result per row of U (complex directions give complex results: F is
        complex-safe)."""
        return np.empty((U.shape[0], self.at_eq.shape[0]), dtype=np.result_type(U, self.at_eq))


def second_differences(WF: Projected, U: np.ndarray, h: float) -> np.ndarray:
    """W B(u, u) for each row u of U:  |u|^2 [F(h u_hat) - 2 F(0) + F(-h u_hat)] / h^2."""
    out = WF.out(U)
    for k, u in enumerate(U):
        nu = np.linalg.norm(u)
        d = (h / nu) * u
        out[k] = (WF(d) - 2.0 * WF.at_eq + WF(-d)) * (nu * nu / (h * h))
    return out


def third_differences(WF: Projected, U: np.ndarray, h: float) -> np.ndarray:
    """W C(u, u, u) for each row u of U:
    |u|^3 [F(2h u_hat) - 2 F(h u_hat) + 2 F(-h u_hat) - F(-2h u_hat)] / (2 h^3)."""
    out = WF.out(U)
    for k, u in enumerate(U):
        nu = np.linalg.norm(u)
        d = (h / nu) * u
        out[k] = (WF(2.0 * d) - 2.0 * WF(d) + 2.0 * WF(-d) - WF(-2.0 * d)) * (nu ** 3 / (2.0 * h ** 3))
    return out


def _fill_symmetric(T: np.ndarray, index: tuple[int, ...], value: np.ndarray) -> None:
    for p in set(permutations(index)):
        T[(slice(None),) + p] = value


def reduced_tensors(F: Callable[[np.ndarray], np.ndarray], x_eq: np.ndarray, V: np.ndarray, W: np.ndarray,
                    params: DifferenceParams = DifferenceParams()) -> tuple[np.ndarray, np.ndarray, int]:
    """(B_r, C_r, residual evaluations) on the basis (V, W) by polarisation of the differences:

        B(a, b)    = [B(a+b, a+b) - B(a-b, a-b)] / 4,
        C(a, a, b) = [C(a+b)^3 - C(a-b)^3 - 2 C(b)^3] / 6,
        C(a, b, c) = [C(a+b+c)^3 - C(a+b-c)^3 - C(a-b+c)^3 + C(a-b-c)^3] / 24,

    C(u)^3 = C(u, u, u); C(b, b, a) reuses C(a+b)^3 and C(a-b)^3 (C is odd: C(-u)^3 = -C(u)^3).
    """
    m = V.shape[1]
    WF = Projected(F, np.asarray(x_eq, dtype=float), W)
    cols = V.T  # rows: basis vectors
    pairs = list(combinations(range(m), 2))
    triples = list(combinations(range(m), 3))
    i2 = np.array([p[0] for p in pairs], dtype=int)
    j2 = np.array([p[1] for p in pairs], dtype=int)
    plus, minus = cols[i2] + cols[j2], cols[i2] - cols[j2]

    B = np.zeros((m, m, m))
    b_diag = second_differences(WF, cols, params.h2)
    B[:, np.arange(m), np.arange(m)] = b_diag.T
    if pairs:
        b_off = (second_differences(WF, plus, params.h2) - second_differences(WF, minus, params.h2)) / 4.0
        B[:, i2, j2] = b_off.T
        B[:, j2, i2] = b_off.T

    C = np.zeros((m, m, m, m))
    c_diag = third_differences(WF, cols, params.h3)
    for i in range(m):
        C[:, i, i, i] = c_diag[i]
    if pairs:
        cp, cm = third_differences(WF, plus, params.h3), third_differences(WF, minus, params.h3)
        for k, (i, j) in enumerate(pairs):
            _fill_symmetric(C, (i, i, j), (cp[k] - cm[k] - 2.0 * c_diag[j]) / 6.0)
            _fill_symmetric(C, (j, j, i), (cp[k] + cm[k] - 2.0 * c_diag[i]) / 6.0)
    if triples:
        t = np.array(triples, dtype=int)
        a, b, c = cols[t[:, 0]], cols[t[:, 1]], cols[t[:, 2]]
        s = [third_differences(WF, a + sb * b + sc * c, params.h3) for sb, sc in ((1, 1), (1, -1), (-1, 1), (-1, -1))]
        abc = (s[0] - s[1] - s[2] + s[3]) / 24.0
        for k, idx in enumerate(triples):
            _fill_symmetric(C, idx, abc[k])
    return B, C, WF.evaluations


def spring_tensor(b_nl: np.ndarray, V: np.ndarray, W: np.ndarray) -> np.ndarray:
    """C_r of the cubic pitch spring alone: the term b_nl alpha^3 of F gives C(u, v, w) =
    6 b_nl u_alpha v_alpha w_alpha, so C_r[:, j, k, l] = 6 (W b_nl) V_alpha,j V_alpha,k V_alpha,l
    (V_alpha = V[1], the alpha row).  On strip theory this is all of C_r; on the flow model the
    difference from reduced_tensors' C_r is the flow's own cubic terms."""
    return 6.0 * np.einsum("i,j,k,l->ijkl", W @ b_nl, V[1], V[1], V[1])


def polarisation_forms(m: int) -> np.ndarray:
    """The linear forms a_d (rows) of the polarisation: e_i; e_i + e_j, e_i - e_j (i < j);
    e_i + e_j + e_k, e_i + e_j - e_k, e_i - e_j + e_k, e_i - e_j - e_k (i < j < k)."""
    eye = np.eye(m)
    rows = [eye]
    pairs = np.array(list(combinations(range(m), 2)), dtype=int).reshape(-1, 2)
    rows += [eye[pairs[:, 0]] + eye[pairs[:, 1]], eye[pairs[:, 0]] - eye[pairs[:, 1]]]
    t = np.array(list(combinations(range(m), 3)), dtype=int).reshape(-1, 3)
    for sb, sc in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        rows.append(eye[t[:, 0]] + sb * eye[t[:, 1]] + sc * eye[t[:, 2]])
    return np.vstack(rows)


def power_sums(B_r: np.ndarray, C_r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Q, P2, P3) with the forms Q = polarisation_forms(m) such that, with z = Q y,

        (1/2) B_r(y, y) = P2 z^2,      (1/6) C_r(y, y, y) = P3 z^3      (powers entrywise),

    from the monomial identities 2 y_i y_j = [(y_i + y_j)^2 - (y_i - y_j)^2] / 2,
    3 y_i^2 y_j = [(y_i + y_j)^3 - (y_i - y_j)^3] / 2 - y_j^3 and
    24 y_i y_j y_k = (+ + )^3 - (+ - )^3 - (- + )^3 + (- - )^3 of y_i + s y_j + t y_k, applied to
    B(y, y) = sum_i B_ii y_i^2 + 2 sum_{i<j} B_ij y_i y_j and C(y, y, y) = sum_i C_iii y_i^3
    + 3 sum_{i != j} C_iij y_i^2 y_j + 6 sum_{i<j<k} C_ijk y_i y_j y_k.  The reduced right-hand
    side then costs two small products whatever m, instead of forming y (x) y (x) y."""
    m = B_r.shape[1]
    Q = polarisation_forms(m)
    pairs = list(combinations(range(m), 2))
    triples = list(combinations(range(m), 3))
    npair = len(pairs)
    P2 = np.zeros((m, Q.shape[0]))
    P3 = np.zeros((m, Q.shape[0]))
    ii = np.arange(m)
    P2[:, :m] = 0.5 * B_r[:, ii, ii]
    P3[:, :m] = C_r[:, ii, ii, ii]
    for k, (i, j) in enumerate(pairs):
        P2[:, m + k] = 0.25 * B_r[:, i, j]
        P2[:, m + npair + k] = -0.25 * B_r[:, i, j]
        c_iij, c_jji = C_r[:, i, i, j], C_r[:, j, j, i]
        P3[:, m + k] = 0.5 * (c_iij + c_jji)
        P3[:, m + npair + k] = 0.5 * (c_jji - c_iij)
        P3[:, j] -= c_iij
        P3[:, i] -= c_jji
    base = m + 2 * npair
    for k, (i, j, h) in enumerate(triples):
        for s, sign in enumerate((1.0, -1.0, -1.0, 1.0)):
            P3[:, base + s * len(triples) + k] = sign * C_r[:, i, j, h] / 4.0
    return Q, P2, P3 / 6.0
