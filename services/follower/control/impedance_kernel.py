"""Compiled (numba) arithmetic of the 1 kHz loop: the task-space terms and the control law.

Same mathematics as the numpy formulation (see `robot_model` and `impedance_controller`
for what each term means), written as explicit loops over the 7 joints and 6 task
coordinates: on these sizes every numpy or LAPACK wrapper call costs 1–20 µs of Python
overhead, while the arithmetic itself is well under a microsecond. The 6×6 symmetric
eigen-decomposition is a Jacobi iteration here too: numba's `np.linalg.eigh` (LAPACK) costs
~10 µs more per cycle in the loop, where its code and workspace are out of cache. The
rotation arithmetic (R_ref Rᵀ and its logarithm) is `services.geometry.so3_kernel`'s.

The kernels take C-contiguous float64 arrays and Python floats, so that one compiled
specialisation serves every caller; `cache=True` keeps the machine code across processes
and the owners call each kernel once at construction, so nothing compiles in the loop.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from services.geometry.so3_kernel import matrix_log_pinocchio, matrix_of, matrix_times_transpose

OK, MASS_NOT_PD, TASK_NOT_PD = 0, 1, 2
"""Status codes of `task_space_terms`."""


@njit(cache=True)
def _cholesky_lower(a: np.ndarray, out: np.ndarray) -> bool:
    """out = L with a = L Lᵀ, from a's lower triangle (out's upper triangle left zero).
    False where a is not positive definite (a pivot ≤ 0 or NaN, as LAPACK's dpotrf)."""
    n = a.shape[0]
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= out[j, k] * out[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        out[j, j] = d
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= out[i, k] * out[j, k]
            out[i, j] = s / d
    return True


@njit(cache=True)
def _lower_inverse(low: np.ndarray, out: np.ndarray) -> None:
    """out = L⁻¹ for lower-triangular L (forward substitution, column by column)."""
    n = low.shape[0]
    for j in range(n):
        out[j, j] = 1.0 / low[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s -= low[i, k] * out[k, j]
            out[i, j] = s / low[i, i]


@njit(cache=True)
def task_space_terms(
    mass: np.ndarray,
    jac: np.ndarray,
    dq: np.ndarray,
    singularity_damping: float,
    placement: np.ndarray,
    tcp_position: np.ndarray,
    tcp_rotation: np.ndarray,
    chol_m_inv: np.ndarray,
    chol: np.ndarray,
    sqrt_lambda: np.ndarray,
    task_inertia: np.ndarray,
    jbar_t: np.ndarray,
    twist: np.ndarray,
) -> int:
    """Fills Lm⁻¹, L, B = L⁻ᵀ, Λ, J̄ᵀ = Λ J M⁻¹ and J q̇ from M and J, and the TCP position
    and rotation from its 4×4 placement; returns the status.

    M = Lm Lmᵀ; X = Lm⁻¹ Jᵀ; J M⁻¹ Jᵀ + δI = XᵀX + δI = L Lᵀ; Λ = L⁻ᵀ L⁻¹;
    J̄ᵀ = Λ Xᵀ Lm⁻¹. The outputs are passed in (e.g. `np.empty`): handing new arrays back
    from numba costs ~1 µs each. Status OK, MASS_NOT_PD or TASK_NOT_PD (outputs then
    meaningless)."""
    n = mass.shape[0]
    m = jac.shape[0]
    for i in range(3):
        tcp_position[i] = placement[i, 3]
        for j in range(3):
            tcp_rotation[i, j] = placement[i, j]
    chol_m = np.zeros((n, n))
    chol_inv = np.zeros((m, m))
    chol_m_inv[:] = 0.0
    chol[:] = 0.0
    if not _cholesky_lower(mass, chol_m):
        return MASS_NOT_PD
    _lower_inverse(chol_m, chol_m_inv)
    x = np.zeros((n, m))  # Lm⁻¹ Jᵀ
    for i in range(n):
        for c in range(m):
            s = 0.0
            for k in range(i + 1):
                s += chol_m_inv[i, k] * jac[c, k]
            x[i, c] = s
    task_inv = np.empty((m, m))
    for a in range(m):
        for b in range(m):
            s = 0.0
            for i in range(n):
                s += x[i, a] * x[i, b]
            task_inv[a, b] = s
        task_inv[a, a] += singularity_damping
    if not _cholesky_lower(task_inv, chol):
        return TASK_NOT_PD
    _lower_inverse(chol, chol_inv)
    for a in range(m):
        for b in range(m):
            sqrt_lambda[a, b] = chol_inv[b, a]
            s = 0.0
            for k in range(max(a, b), m):
                s += chol_inv[k, a] * chol_inv[k, b]
            task_inertia[a, b] = s
    y = np.zeros((m, n))  # Λ Xᵀ
    for a in range(m):
        for i in range(n):
            s = 0.0
            for c in range(m):
                s += task_inertia[a, c] * x[i, c]
            y[a, i] = s
        for j in range(n):
            s = 0.0
            for i in range(j, n):
                s += y[a, i] * chol_m_inv[i, j]
            jbar_t[a, j] = s
        s = 0.0
        for j in range(n):
            s += jac[a, j] * dq[j]
        twist[a] = s
    return OK


@njit(cache=True)
def symmetric_eigen(a: np.ndarray, w: np.ndarray, v: np.ndarray) -> None:
    """Eigenvalues w and eigenvectors v (columns) of symmetric `a` by cyclic Jacobi
    rotations (a is overwritten); to rounding, as LAPACK's but with no call, copy or
    workspace: on a 6×6 it converges in 4–5 sweeps."""
    n = a.shape[0]
    for i in range(n):
        for j in range(n):
            v[i, j] = 1.0 if i == j else 0.0
    for _ in range(30):
        off = 0.0
        diag = 0.0
        for p in range(n):
            diag += a[p, p] * a[p, p]
            for q in range(p + 1, n):
                off += a[p, q] * a[p, q]
        if off <= 1e-36 * diag:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = a[p, q]
                if apq == 0.0:
                    continue
                # rotation in the (p, q) plane that zeroes a[p, q]: t = tan φ, the smaller
                # root of t² + 2θt − 1 = 0 with θ = cot 2φ = (a_qq − a_pp) / (2 a_pq)
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    akp, akq = a[k, p], a[k, q]
                    a[k, p] = c * akp - s * akq
                    a[k, q] = s * akp + c * akq
                for k in range(n):
                    apk, aqk = a[p, k], a[q, k]
                    a[p, k] = c * apk - s * aqk
                    a[q, k] = s * apk + c * aqk
                for k in range(n):
                    vkp, vkq = v[k, p], v[k, q]
                    v[k, p] = c * vkp - s * vkq
                    v[k, q] = s * vkp + c * vkq
    for i in range(n):
        w[i] = a[i, i]


@njit(cache=True)
def _limit_force(wrench: np.ndarray, rotation: np.ndarray, limit: float, tool: bool) -> bool:
    """Clip each of fx, fy, fz to ±limit, in the base frame or (tool) in Rᵀ f."""
    if not tool:
        if max(abs(wrench[0]), abs(wrench[1]), abs(wrench[2])) <= limit:
            return False
        for i in range(3):
            wrench[i] = min(max(wrench[i], -limit), limit)
        return True
    local = np.empty(3)
    for j in range(3):
        local[j] = (
            wrench[0] * rotation[0, j] + wrench[1] * rotation[1, j] + wrench[2] * rotation[2, j]
        )
    if max(abs(local[0]), abs(local[1]), abs(local[2])) <= limit:
        return False
    for j in range(3):
        local[j] = min(max(local[j], -limit), limit)
    for i in range(3):
        wrench[i] = (
            rotation[i, 0] * local[0] + rotation[i, 1] * local[1] + rotation[i, 2] * local[2]
        )
    return True


@njit(cache=True)
def impedance_law(
    reference_position: np.ndarray,
    reference_rotation: np.ndarray,
    reference_twist: np.ndarray,
    tcp_position: np.ndarray,
    tcp_rotation: np.ndarray,
    tcp_twist: np.ndarray,
    task_inertia_inv_chol: np.ndarray,
    task_inertia_sqrt: np.ndarray,
    jacobian_bar_t: np.ndarray,
    jacobian: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    nonlinear_effects: np.ndarray,
    stiffness: np.ndarray,
    two_xi_sqrt_stiffness: np.ndarray,
    kn_target: np.ndarray,
    tau_limit: np.ndarray,
    nullspace_stiffness: float,
    nullspace_damping: float,
    max_force: float,
    tool_frame: bool,
    torque: np.ndarray,
    wrench: np.ndarray,
    error: np.ndarray,
) -> tuple[bool, bool]:
    """`CartesianImpedanceController`'s law: fills τ (clipped), F and x̃; returns
    (force_limited, torque_limited). D ẋ̃ = 2ξ (B V √W)(B V)ᵀ ẋ̃ with B⁻¹ K B⁻ᵀ = V W Vᵀ
    (D never formed); τ = Jᵀ (F − J̄ᵀ τ₀) + τ₀ + C q̇ + g."""
    m = jacobian.shape[0]
    n = jacobian.shape[1]
    for i in range(3):
        error[i] = reference_position[i] - tcp_position[i]
    relative = matrix_times_transpose(matrix_of(reference_rotation), matrix_of(tcp_rotation))
    error[3], error[4], error[5] = matrix_log_pinocchio(relative)  # of R_ref Rᵀ
    # (2ξ)² B⁻¹ K B⁻ᵀ = V W' Vᵀ with B⁻¹ = Lᵀ: then √W' = 2ξ √W directly
    scaled_sq = np.empty((m, m))
    for a in range(m):
        for b in range(a + 1):
            s = 0.0
            for i in range(max(a, b), m):  # L is lower triangular
                c = two_xi_sqrt_stiffness[i]
                s += c * c * task_inertia_inv_chol[i, a] * task_inertia_inv_chol[i, b]
            scaled_sq[a, b] = s
            scaled_sq[b, a] = s
    w, v = np.empty(m), np.empty((m, m))
    symmetric_eigen(scaled_sq, w, v)
    bv = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            s = 0.0
            for k in range(m):
                s += task_inertia_sqrt[i, k] * v[k, j]
            bv[i, j] = s
    for i in range(m):
        wrench[i] = stiffness[i] * error[i]
    spring_limited = _limit_force(wrench, tcp_rotation, max_force, tool_frame)
    projected = np.empty(m)  # √|W'| (B V)ᵀ ẋ̃   (abs: K may have zeros)
    for j in range(m):
        s = 0.0
        for i in range(m):
            s += (reference_twist[i] - tcp_twist[i]) * bv[i, j]
        projected[j] = math.sqrt(abs(w[j])) * s
    for i in range(m):
        s = 0.0
        for j in range(m):
            s += bv[i, j] * projected[j]
        wrench[i] += s
    force_limited = _limit_force(wrench, tcp_rotation, max_force, tool_frame) or spring_limited
    tau0 = np.empty(n)
    for j in range(n):
        tau0[j] = kn_target[j] - nullspace_stiffness * q[j] - nullspace_damping * dq[j]
    task = np.empty(m)  # F − J̄ᵀ τ₀
    for a in range(m):
        s = 0.0
        for j in range(n):
            s += jacobian_bar_t[a, j] * tau0[j]
        task[a] = wrench[a] - s
    torque_limited = False
    for j in range(n):
        s = 0.0
        for a in range(m):
            s += task[a] * jacobian[a, j]
        t = s + tau0[j] + nonlinear_effects[j]
        c = t
        if c < -tau_limit[j]:
            c = -tau_limit[j]
        if c > tau_limit[j]:
            c = tau_limit[j]
        torque_limited = torque_limited or c != t
        torque[j] = c
    return force_limited, torque_limited


@njit(cache=True)
def momentum_observer_step(
    mass: np.ndarray,
    mass_prev: np.ndarray,
    dq: np.ndarray,
    nonlinear_effects: np.ndarray,
    applied_torque: np.ndarray,
    p0: np.ndarray,
    integral: np.ndarray,
    drive_prev: np.ndarray,
    external_prev: np.ndarray,
    period: float,
    gain: float,
    rate: float,
    jacobian_bar_t: np.ndarray,
    external: np.ndarray,
    drive: np.ndarray,
    wrench: np.ndarray,
) -> None:
    """One step of `MomentumObserver` after its first: integral += T (drive_prev + r_prev)
    (in place), r = K_O (M q̇ − p₀ − integral), drive = τ + (M − M_prev) q̇ / T − (C q̇ + g),
    and the TCP wrench J̄ᵀ r."""
    n = dq.shape[0]
    for i in range(n):
        momentum = 0.0
        momentum_prev = 0.0
        for j in range(n):
            momentum += mass[i, j] * dq[j]
            momentum_prev += mass_prev[i, j] * dq[j]
        integral[i] += period * (drive_prev[i] + external_prev[i])
        external[i] = gain * (momentum - p0[i] - integral[i])
        drive[i] = applied_torque[i] + (momentum - momentum_prev) * rate - nonlinear_effects[i]
    for a in range(wrench.shape[0]):
        s = 0.0
        for j in range(n):
            s += jacobian_bar_t[a, j] * external[j]
        wrench[a] = s


@njit(cache=True)
def flange_wrench_at_tcp(
    sensordata: np.ndarray,
    force_adr: int,
    torque_adr: int,
    flange_rotation: np.ndarray,
    flange_position: np.ndarray,
    tcp_position: np.ndarray,
    tool_com: np.ndarray,
    weight: np.ndarray,
    out: np.ndarray,
) -> None:
    """`SimRobot.flange_wrench_at_tcp`'s balance of the tool (same operations):
    f = −f_s − m g, m_tcp = −t_s − (p_s − p_tcp) × f_s − (c − p_tcp) × m g, with the sensor
    readings rotated to the base frame by the row-major 3×3 `flange_rotation`."""
    r = flange_rotation
    fa, fb, fc = sensordata[force_adr], sensordata[force_adr + 1], sensordata[force_adr + 2]
    ta, tb, tc = sensordata[torque_adr], sensordata[torque_adr + 1], sensordata[torque_adr + 2]
    fx = r[0] * fa + r[1] * fb + r[2] * fc
    fy = r[3] * fa + r[4] * fb + r[5] * fc
    fz = r[6] * fa + r[7] * fb + r[8] * fc
    tx = r[0] * ta + r[1] * tb + r[2] * tc
    ty = r[3] * ta + r[4] * tb + r[5] * tc
    tz = r[6] * ta + r[7] * tb + r[8] * tc
    px, py, pz = tcp_position[0], tcp_position[1], tcp_position[2]
    ax, ay, az = flange_position[0] - px, flange_position[1] - py, flange_position[2] - pz
    bx, by, bz = tool_com[0] - px, tool_com[1] - py, tool_com[2] - pz
    wx, wy, wz = weight[0], weight[1], weight[2]
    out[0] = -fx - wx
    out[1] = -fy - wy
    out[2] = -fz - wz
    out[3] = -tx - (ay * fz - az * fy) - (by * wz - bz * wy)
    out[4] = -ty - (az * fx - ax * fz) - (bz * wx - bx * wz)
    out[5] = -tz - (ax * fy - ay * fx) - (bx * wy - by * wx)
