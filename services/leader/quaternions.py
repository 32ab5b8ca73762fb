"""Unit quaternions (w, x, y, z), the wire's order, in plain Python floats.

The leader's devices compose a few rotations every millisecond; on 3- and 4-vectors plain
floats are several times faster than numpy calls (np.cross alone costs ~10 µs). Functions take
any sequence and return tuples. Rotation vectors (axis × angle) are spatial:
`multiply(from_rotvec(ω), q)` rotates q by ω in the base frame, as the hand model and the cues
use them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from services.geometry.so3 import compose as multiply
from services.geometry.so3 import inverse as conjugate

Quat = tuple[float, float, float, float]
Vec = tuple[float, float, float]
IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)


def as_quat(q: Sequence[float]) -> Quat:
    """Normalised, with w >= 0 (one of the two equal signs)."""
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 0.0 or not math.isfinite(n):
        raise ValueError("a zero or non-finite quaternion")
    if w < 0.0:
        n = -n
    return (float(w / n), float(x / n), float(y / n), float(z / n))


def dot(a: Sequence[float], b: Sequence[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


def cross(a: Sequence[float], b: Sequence[float]) -> Vec:
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def to_matrix(q: Sequence[float]) -> tuple[Vec, Vec, Vec]:
    """Rows of R(q)."""
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def from_axes(x: Sequence[float], y: Sequence[float], z: Sequence[float]) -> Quat:
    """The rotation whose columns are the orthonormal axes x, y, z (Shepperd's method)."""
    m00, m10, m20 = x
    m01, m11, m21 = y
    m02, m12, m22 = z
    trace = m00 + m11 + m22
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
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
    return as_quat(q)


def rotate(q: Sequence[float], v: Sequence[float]) -> Vec:
    """R(q) v, without building the matrix."""
    w, ux, uy, uz = q
    vx, vy, vz = v
    tx = 2.0 * (uy * vz - uz * vy)
    ty = 2.0 * (uz * vx - ux * vz)
    tz = 2.0 * (ux * vy - uy * vx)
    return (
        vx + w * tx + uy * tz - uz * ty,
        vy + w * ty + uz * tx - ux * tz,
        vz + w * tz + ux * ty - uy * tx,
    )


def z_axis(q: Sequence[float]) -> Vec:
    """R(q) [0, 0, 1]: the probe's axis for a TCP orientation."""
    w, x, y, z = q
    return (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))


def from_rotvec(v: Sequence[float]) -> Quat:
    x, y, z = v
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return as_quat((1.0, 0.5 * x, 0.5 * y, 0.5 * z))
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), s * x, s * y, s * z)


def to_rotvec(q: Sequence[float]) -> Vec:
    """Axis × angle of the shorter of the two rotations q and −q stand for."""
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    k = 2.0 * math.atan2(s, w) / s
    return (k * x, k * y, k * z)


def error_rotvec(target: Sequence[float], current: Sequence[float]) -> Vec:
    """The spatial rotation vector that takes `current` to `target`."""
    return to_rotvec(multiply(target, conjugate(current)))


def slerp(q0: Sequence[float], q1: Sequence[float], s: float) -> Quat:
    """Constant-rate interpolation along the shorter arc, s in [0, 1]."""
    step = to_rotvec(multiply(q1, conjugate(q0)))
    return as_quat(multiply(from_rotvec((s * step[0], s * step[1], s * step[2])), q0))


def frame(z: Sequence[float], x_hint: Sequence[float]) -> Quat:
    """The orientation whose z is `z` and whose x is `x_hint` made normal to it."""
    n = math.sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2])
    zz = (z[0] / n, z[1] / n, z[2] / n)
    d = x_hint[0] * zz[0] + x_hint[1] * zz[1] + x_hint[2] * zz[2]
    x = (x_hint[0] - d * zz[0], x_hint[1] - d * zz[1], x_hint[2] - d * zz[2])
    nx = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    if nx < 1e-9:  # hint along z: any normal direction will do
        x = cross(zz, (1.0, 0.0, 0.0) if abs(zz[0]) < 0.9 else (0.0, 1.0, 0.0))
        nx = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    xx = (x[0] / nx, x[1] / nx, x[2] / nx)
    return from_axes(xx, cross(zz, xx), zz)
