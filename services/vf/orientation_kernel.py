"""The orientation fixture's per-cycle arithmetic, compiled (numba).

`OrientationFixture` documents the method (Shen et al. 2024's conic constraints on the
rotation increment, linearised at R_old, the CBF demand capped so a step toward the ideal
frame stays feasible). In plain Python floats a cycle was about 60 µs of 3×3 products,
logarithms and exponentials; here it is two calls around the QP. The SO(3) arithmetic is
`services.geometry.so3_kernel`'s: `so3`'s own functions, compiled from their source.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from services.geometry.so3 import IDENTITY_MATRIX
from services.geometry.so3_kernel import (
    matrix_compose,
    matrix_exp,
    matrix_log,
    matrix_transpose_times,
)


@njit(cache=True, nogil=True)
def cone_rows_into(r_old: tuple, rc: tuple, ct: tuple, a: np.ndarray, h: np.ndarray) -> None:
    """a_i = e_i × (R_oldᵀ e_iᶜ) (a_i·u: first-order change of h_i under R_old·exp([u]×)),
    h_i = e_iᵀ R_oldᵀ e_iᶜ − cos θ_i (≥ 0 inside cone i)."""
    w = matrix_transpose_times(r_old, rc)
    a[0, 0], a[0, 1], a[0, 2] = 0.0, -w[6], w[3]
    a[1, 0], a[1, 1], a[1, 2] = w[7], 0.0, -w[1]
    a[2, 0], a[2, 1], a[2, 2] = -w[5], w[2], 0.0
    h[0], h[1], h[2] = w[0] - ct[0], w[4] - ct[1], w[8] - ct[2]


@njit(cache=True, nogil=True)
def prepare(
    r_old: tuple, r_ref: tuple, rc: tuple, ct: tuple, g: float, umax: float,
    u: np.ndarray, a: np.ndarray, rhs: np.ndarray,
) -> bool:  # fmt: skip
    """The operator's bounded increment into u, the cone rows a·u ≥ rhs into a, rhs;
    True when u already satisfies them (no QP needed)."""
    ux, uy, uz = matrix_log(matrix_transpose_times(r_old, r_ref))
    nu = math.sqrt(ux * ux + uy * uy + uz * uz)
    if nu > umax:
        f = umax / nu
        ux, uy, uz = ux * f, uy * f, uz * f
    u[0], u[1], u[2] = ux, uy, uz
    h = np.empty(3)
    cone_rows_into(r_old, rc, ct, a, h)
    ok = True
    for i in range(3):
        rhs[i] = -g * h[i]
        if a[i, 0] * ux + a[i, 1] * uy + a[i, 2] * uz < rhs[i]:
            ok = False
    if ok:
        return True
    if min(h[0], min(h[1], h[2])) < 0.0:  # cap the demand: a step toward R_c stays feasible
        vx, vy, vz = matrix_log(matrix_transpose_times(r_old, rc))
        nv = math.sqrt(vx * vx + vy * vy + vz * vz)
        for i in range(3):
            if h[i] < 0.0:
                gain = (a[i, 0] * vx + a[i, 1] * vy + a[i, 2] * vz) / nv if nv > 1e-12 else 0.0
                rhs[i] = min(rhs[i], 0.5 * umax * max(gain, 0.0))
    return False


@njit(cache=True, nogil=True)
def finish(
    r_old: tuple, rc: tuple, ct: tuple, u: np.ndarray, a: np.ndarray, rhs: np.ndarray,
    solved: bool,
) -> tuple:  # fmt: skip
    """R_new = R_old·exp([u]×), and the cones that bind: bit i set when cone i's row is
    tight at a solved u or R_new lies outside cone i."""
    r_new = matrix_compose(r_old, matrix_exp((u[0], u[1], u[2])))
    if not solved:
        return r_new, 0
    w = matrix_transpose_times(r_new, rc)
    hn = (w[0] - ct[0], w[4] - ct[1], w[8] - ct[2])
    mask = 0
    for i in range(3):
        tight = a[i, 0] * u[0] + a[i, 1] * u[1] + a[i, 2] * u[2] - rhs[i] <= 1e-9
        if tight or hn[i] < 0.0:
            mask |= 1 << i
    return r_new, mask


def warm_up() -> None:
    """Compile (or load from numba's cache) before any 1 kHz loop calls these."""
    eye = IDENTITY_MATRIX
    ct = (0.9, 0.9, 0.9)
    u, a, rhs = np.zeros(3), np.zeros((3, 3)), np.zeros(3)
    prepare(eye, eye, eye, ct, 0.01, 0.002, u, a, rhs)
    cone_rows_into(eye, eye, ct, a, rhs)
    finish(eye, eye, ct, u, a, rhs, True)
