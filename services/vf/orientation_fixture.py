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

from services.vf.qp_solver import QPSolver
from services.vf.rotations import Mat, mat_mul, mat_tmul, so3_exp, so3_log

_MRAD = 1000.0


@dataclass
class OrientationStep:
    orientation: Mat
    active: bool
    active_cones: tuple[int, ...]
    failed: bool


def cone_values(r: Mat, rc: Mat, cos_theta: tuple[float, float, float]) -> tuple[float, ...]:
    """h_i = (R e_i)·(R_c e_i) − cos θ_i: ≥ 0 inside cone i."""
    w = mat_tmul(r, rc)  # w[:, i] = Rᵀ c_i; h_i = w[i, i] − cos θ_i
    return (w[0] - cos_theta[0], w[4] - cos_theta[1], w[8] - cos_theta[2])


def cone_rows(r_old: Mat, rc: Mat, cos_theta: tuple[float, float, float]
              ) -> tuple[list[tuple[float, float, float]], list[float]]:  # fmt: skip
    """(a_i, h_i): a_i·u is the first-order change of h_i under R_old·exp([u]×).

    a_i = −(R_oldᵀ e_iᶜ)ᵀ [e_i]× = e_i × (R_oldᵀ e_iᶜ).
    """
    w = mat_tmul(r_old, rc)
    w0 = (w[0], w[3], w[6])
    w1 = (w[1], w[4], w[7])
    w2 = (w[2], w[5], w[8])
    a = [(0.0, -w0[2], w0[1]), (w1[2], 0.0, -w1[0]), (-w2[1], w2[0], 0.0)]
    h = [w0[0] - cos_theta[0], w1[1] - cos_theta[1], w2[2] - cos_theta[2]]
    return a, h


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

    def step(self, r_old: Mat, r_ref: Mat, rc: Mat, dt: float) -> OrientationStep:
        umax = self.max_angular_speed * dt
        g = min(self.gamma_per_s * dt, 1.0)
        ux, uy, uz = so3_log(mat_tmul(r_old, r_ref))
        nu = math.sqrt(ux * ux + uy * uy + uz * uz)
        if nu > umax:
            f = umax / nu
            ux, uy, uz = ux * f, uy * f, uz * f
        a, h = cone_rows(r_old, rc, self.cos_theta)  # type: ignore[arg-type]
        rhs = [-g * hi for hi in h]
        ok = True
        for i in range(3):
            ai = a[i]
            if ai[0] * ux + ai[1] * uy + ai[2] * uz < rhs[i]:
                ok = False
        if ok:
            return OrientationStep(mat_mul(r_old, so3_exp((ux, uy, uz))), False, (), False)
        if min(h) < 0.0:  # cap the demand: a step toward R_c must stay feasible
            vx, vy, vz = so3_log(mat_tmul(r_old, rc))
            nv = math.sqrt(vx * vx + vy * vy + vz * vz)
            for i in range(3):
                if h[i] < 0.0:
                    ai = a[i]
                    gain = (ai[0] * vx + ai[1] * vy + ai[2] * vz) / nv if nv > 1e-12 else 0.0
                    rhs[i] = min(rhs[i], 0.5 * umax * max(gain, 0.0))
        am = np.array(a)
        bm = np.array(rhs)  # (the box |u_j| ≤ umax bounds |u| by √3·umax)
        z = self.solver.solve(np.array((ux * _MRAD, uy * _MRAD, uz * _MRAD)), am, bm * _MRAD,
                              umax * _MRAD)  # fmt: skip
        zl = z.tolist() if z is not None else [math.nan] * 3
        u = (zl[0] / _MRAD, zl[1] / _MRAD, zl[2] / _MRAD)
        if not math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) <= 2.0 * umax:
            self.failed_solves += 1  # failed, infeasible or non-finite: hold
            return OrientationStep(r_old, True, (), True)
        tight = [
            a[i][0] * u[0] + a[i][1] * u[1] + a[i][2] * u[2] - rhs[i] <= 1e-9 for i in range(3)
        ]
        r_new = mat_mul(r_old, so3_exp(u))
        hn = cone_values(r_new, rc, self.cos_theta)  # type: ignore[arg-type]
        cones = tuple(i for i in range(3) if tight[i] or hn[i] < 0.0)
        return OrientationStep(r_new, True, cones, False)
