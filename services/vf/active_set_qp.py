"""An exact dual active-set solver for the fixtures' 3-variable QP, compiled (numba).

    min ½‖z − target‖²  s.t.  A z ≥ b,  −bound ≤ z_j ≤ bound

The Goldfarb–Idnani dual method (Math. Programming 27, 1983) with a unit Hessian: start at
the unconstrained minimum z = target, add the most violated constraint, step along its
normal projected off the active normals (primal step) or shed an active constraint whose
multiplier reaches zero (dual step), until every constraint holds. With three variables at
most three constraints are active, so each iteration is a 3×3 solve; the problem never
leaves the CPU cache and no Python object is made. It is exact (an active-set method, not
an iterative one), and tests check it against DAQP, quadprog and a brute-force reference.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_MAX_ITER = 200


@njit(cache=True, nogil=True)
def _normal(a: np.ndarray, m: int, i: int, out: np.ndarray) -> None:
    """Row i of [A; I; −I] (the box as six more rows) into out."""
    if i < m:
        out[0], out[1], out[2] = a[i, 0], a[i, 1], a[i, 2]
        return
    j = (i - m) % 3
    out[0] = out[1] = out[2] = 0.0
    out[j] = 1.0 if i - m < 3 else -1.0


@njit(cache=True, nogil=True)
def _rhs(b: np.ndarray, m: int, i: int, bound: float) -> float:
    return b[i] if i < m else -bound


@njit(cache=True, nogil=True)
def _solve_gram(nmat: np.ndarray, q: int, v: np.ndarray, r: np.ndarray) -> bool:
    """r := (NᵀN)⁻¹ Nᵀ v for the q ≤ 3 active normals (columns of nmat); False if singular."""
    g = np.empty((3, 3))
    rhs = np.empty(3)
    for i in range(q):
        rhs[i] = nmat[0, i] * v[0] + nmat[1, i] * v[1] + nmat[2, i] * v[2]
        for j in range(q):
            g[i, j] = nmat[0, i] * nmat[0, j] + nmat[1, i] * nmat[1, j] + nmat[2, i] * nmat[2, j]
    # Gaussian elimination with partial pivoting (q ≤ 3)
    for c in range(q):
        p = c
        for i in range(c + 1, q):
            if abs(g[i, c]) > abs(g[p, c]):
                p = i
        if abs(g[p, c]) < 1e-14:
            return False
        if p != c:
            for j in range(q):
                g[c, j], g[p, j] = g[p, j], g[c, j]
            rhs[c], rhs[p] = rhs[p], rhs[c]
        for i in range(c + 1, q):
            f = g[i, c] / g[c, c]
            for j in range(c, q):
                g[i, j] -= f * g[c, j]
            rhs[i] -= f * rhs[c]
    for c in range(q - 1, -1, -1):
        s = rhs[c]
        for j in range(c + 1, q):
            s -= g[c, j] * r[j]
        r[c] = s / g[c, c]
    return True


@njit(cache=True, nogil=True)
def solve_qp3(
    target: np.ndarray, a: np.ndarray, b: np.ndarray, m: int, bound: float, out: np.ndarray,
    tol: float = 1e-9,
) -> int:  # fmt: skip
    """Solve into `out` (3,); returns the number of iterations, or −1 (infeasible or not
    converged: the caller holds its last pose)."""
    total = m + 6
    z0, z1, z2 = target[0], target[1], target[2]
    active = np.empty(3, np.int64)
    u = np.zeros(3)
    nmat = np.empty((3, 3))
    r = np.zeros(3)
    npv = np.empty(3)
    tmp = np.empty(3)
    q = 0
    for it in range(_MAX_ITER):
        # most violated constraint
        worst = -tol
        p = -1
        for i in range(total):
            _normal(a, m, i, tmp)
            s = tmp[0] * z0 + tmp[1] * z1 + tmp[2] * z2 - _rhs(b, m, i, bound)
            if s < worst:
                worst = s
                p = i
        if p < 0:
            out[0], out[1], out[2] = z0, z1, z2
            return it
        _normal(a, m, p, npv)
        bp = _rhs(b, m, p, bound)
        u_p = 0.0
        while True:
            if q > 0:
                if not _solve_gram(nmat, q, npv, r):
                    return -1
            d0, d1, d2 = npv[0], npv[1], npv[2]
            for j in range(q):
                d0 -= nmat[0, j] * r[j]
                d1 -= nmat[1, j] * r[j]
                d2 -= nmat[2, j] * r[j]
            # three active normals span R³: p is in their span, only a dual step is possible
            # (and a fourth active row would overrun the 3-row work arrays)
            dd = d0 * d0 + d1 * d1 + d2 * d2 if q < 3 else 0.0
            # dual step length: first active multiplier to reach zero
            t1 = math.inf
            k = -1
            for j in range(q):
                if r[j] > 1e-14:
                    tj = u[j] / r[j]
                    if tj < t1:
                        t1 = tj
                        k = j
            s_p = npv[0] * z0 + npv[1] * z1 + npv[2] * z2 - bp
            t2 = -s_p / dd if dd > 1e-20 else math.inf
            t = min(t1, t2)
            if t == math.inf:
                return -1  # infeasible
            if t2 < math.inf:
                z0 += t * d0
                z1 += t * d1
                z2 += t * d2
            for j in range(q):
                u[j] -= t * r[j]
            u_p += t
            if t == t2:  # p becomes active
                active[q] = p
                u[q] = u_p
                nmat[0, q], nmat[1, q], nmat[2, q] = npv[0], npv[1], npv[2]
                q += 1
                break
            # drop active constraint k and try p again
            for j in range(k, q - 1):
                active[j] = active[j + 1]
                u[j] = u[j + 1]
                nmat[0, j], nmat[1, j], nmat[2, j] = nmat[0, j + 1], nmat[1, j + 1], nmat[2, j + 1]
            q -= 1
            if q == 0:
                r[0] = 0.0
    return -1


def warm_up() -> None:
    """Compile (or load from numba's cache) before a 1 kHz loop needs it."""
    solve_qp3(np.ones(3), np.ones((1, 3)), np.zeros(1), 1, 1.0, np.zeros(3))
