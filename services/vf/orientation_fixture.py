"""Conic-constraint fixture on the orientation (Shen et al. 2024, paper eq. 5).

Per cycle, on the rotation increment u (body frame: R = R_old·exp([u]×)):
    min ‖u − u_r‖,  u_r = log(R_oldᵀ R_ref),
    s.t. −e_iᶜᵀ R_old [e_iʷ]× u ≥ −γ (e_iʷᵀ R_oldᵀ e_iᶜ − cos θ_i),  i = x, y, z,
linearised at R_old (the previous constrained orientation), γ linear (a rate × dt, 0.01 per
cycle at 1 kHz), |u_j| bounded per cycle so the linearisation holds. The left-hand side is
the first-order change of h_i(R) = e_iᵀ Rᵀ e_iᶜ − cos θ_i; a test checks it numerically.

Outside a cone the CBF asks h_i to grow by γ|h_i| per cycle; far outside that may exceed
what the bounded step can give, so the demand is capped at half of what a step toward the
ideal frame achieves. That step raises every h_i, so the QP is always feasible: never a
trap, whatever the operator does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from services.geometry.so3 import Matrix, matrix_transpose_times
from services.vf.orientation_kernel import cone_rows_into, finish, prepare
from services.vf.qp_solver import QPSolver

_MRAD = 1000.0


@dataclass
class OrientationStep:
    orientation: Matrix
    active: bool
    active_cones: tuple[int, ...]
    failed: bool


def cone_values(r: Matrix, rc: Matrix, cos_theta: tuple[float, float, float]) -> tuple[float, ...]:
    """h_i = (R e_i)·(R_c e_i) − cos θ_i: ≥ 0 inside cone i."""
    w = matrix_transpose_times(r, rc)  # w[:, i] = Rᵀ c_i; h_i = w[i, i] − cos θ_i
    return (w[0] - cos_theta[0], w[4] - cos_theta[1], w[8] - cos_theta[2])


def cone_rows(r_old: Matrix, rc: Matrix, cos_theta: tuple[float, float, float]
              ) -> tuple[list[tuple[float, float, float]], list[float]]:  # fmt: skip
    """(a_i, h_i): a_i·u is the first-order change of h_i under R_old·exp([u]×).

    a_i = −(R_oldᵀ e_iᶜ)ᵀ [e_i]× = e_i × (R_oldᵀ e_iᶜ) (the compiled rows the fixture uses).
    """
    a, h = np.zeros((3, 3)), np.zeros(3)
    cone_rows_into(r_old, rc, cos_theta, a, h)
    return [tuple(r) for r in a.tolist()], h.tolist()


class OrientationFixture:
    def __init__(
        self,
        solver: QPSolver,
        cone_half_angles: tuple[float, float, float] = (0.4, 0.4, 0.4),
        gamma_per_s: float = 10.0,
        max_angular_speed: float = 2.0,
    ) -> None:
        self.solver = solver
        self.cos_theta = tuple(math.cos(t) for t in cone_half_angles)
        self.gamma_per_s = gamma_per_s
        self.max_angular_speed = max_angular_speed
        self.failed_solves = 0
        self._u = np.zeros(3)
        self._a = np.zeros((3, 3))
        self._rhs = np.zeros(3)

    def step(self, r_old: Matrix, r_ref: Matrix, rc: Matrix, dt: float) -> OrientationStep:
        umax = self.max_angular_speed * dt
        g = min(self.gamma_per_s * dt, 1.0)
        u, a, rhs = self._u, self._a, self._rhs
        if prepare(r_old, r_ref, rc, self.cos_theta, g, umax, u, a, rhs):
            r_new, _ = finish(r_old, rc, self.cos_theta, u, a, rhs, False)
            return OrientationStep(r_new, False, (), False)
        # (the box |u_j| ≤ umax bounds |u| by √3·umax)
        z = self.solver.solve(u * _MRAD, a, rhs * _MRAD, umax * _MRAD)
        if z is not None:
            np.multiply(z, 1.0 / _MRAD, out=u)
        zl = u.tolist() if z is not None else [math.nan] * 3
        if not math.sqrt(zl[0] * zl[0] + zl[1] * zl[1] + zl[2] * zl[2]) <= 2.0 * umax:
            self.failed_solves += 1  # failed, infeasible or non-finite: hold
            return OrientationStep(r_old, True, (), True)
        r_new, mask = finish(r_old, rc, self.cos_theta, u, a, rhs, True)
        cones = tuple(i for i in range(3) if mask >> i & 1)
        return OrientationStep(r_new, True, cones, False)
