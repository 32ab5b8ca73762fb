"""Unit quaternions (w, x, y, z), the wire's order, and rotation matrices.

Plain Python floats: on 4-vectors they are several times faster than numpy calls, and the
safety layer runs every millisecond.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Quaternion = tuple[float, float, float, float]
IDENTITY: Quaternion = (1.0, 0.0, 0.0, 0.0)


def quat_multiply(a: Sequence[float], b: Sequence[float]) -> Quaternion:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_conjugate(q: Sequence[float]) -> Quaternion:
    return (q[0], -q[1], -q[2], -q[3])


def quat_norm(q: Sequence[float]) -> float:
    return math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


def quat_normalise(q: Sequence[float]) -> Quaternion:
    n = quat_norm(q)
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def quat_angle(a: Sequence[float], b: Sequence[float]) -> float:
    """Rotation angle (rad, in [0, π]) between two unit quaternions."""
    dot = abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
    return 2.0 * math.acos(min(1.0, dot))


def quat_step_toward(
    current: Sequence[float], target: Sequence[float], max_angle: float
) -> tuple[Quaternion, bool]:
    """Rotate `current` toward `target` by at most `max_angle` (geodesic). Returns (q, limited)."""
    e = quat_multiply(target, quat_conjugate(current))
    if e[0] < 0.0:
        e = (-e[0], -e[1], -e[2], -e[3])
    s = math.sqrt(e[1] * e[1] + e[2] * e[2] + e[3] * e[3])
    angle = 2.0 * math.atan2(s, e[0])
    if angle <= max_angle or s < 1e-12:
        return (float(target[0]), float(target[1]), float(target[2]), float(target[3])), False
    half = 0.5 * max_angle
    k = math.sin(half) / s
    step = (math.cos(half), e[1] * k, e[2] * k, e[3] * k)
    return quat_normalise(quat_multiply(step, current)), True


def quat_to_matrix(q: Sequence[float]) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(r: np.ndarray) -> Quaternion:
    """Shepperd's method, w ≥ 0."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = np.asarray(r, float).tolist()
    trace = m00 + m11 + m22
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    if q[0] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return quat_normalise(q)
