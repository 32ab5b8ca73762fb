"""SO(3) helpers in plain floats: a 3x3 matrix is a row-major 9-tuple, a quaternion (w,x,y,z).

At 1 kHz every numpy call costs about a microsecond, so these tiny operations are done with
Python floats (a few hundred nanoseconds each) instead of numpy arrays.
"""

from __future__ import annotations

import math

Mat = tuple[float, float, float, float, float, float, float, float, float]
Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]

IDENTITY: Mat = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def quat_to_mat(q: Quat) -> Mat:
    """Rotation matrix of a (w, x, y, z) quaternion (normalised here)."""
    w, x, y, z = q
    n = w * w + x * x + y * y + z * z
    s = 2.0 / n if n > 0.0 else 0.0
    wx, wy, wz = s * w * x, s * w * y, s * w * z
    xx, xy, xz = s * x * x, s * x * y, s * x * z
    yy, yz, zz = s * y * y, s * y * z, s * z * z
    return (
        1.0 - yy - zz, xy - wz, xz + wy,
        xy + wz, 1.0 - xx - zz, yz - wx,
        xz - wy, yz + wx, 1.0 - xx - yy,
    )  # fmt: skip


def mat_to_quat(m: Mat) -> Quat:
    """Unit quaternion (w >= 0) of a rotation matrix (Shepperd's method)."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2.0
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2.0
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2.0
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        n = -n
    return (w / n, x / n, y / n, z / n)


def mat_mul(a: Mat, b: Mat) -> Mat:
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (
        a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
        a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
        a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8,
    )  # fmt: skip


def mat_tmul(a: Mat, b: Mat) -> Mat:
    """a^T b."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (
        a0 * b0 + a3 * b3 + a6 * b6, a0 * b1 + a3 * b4 + a6 * b7, a0 * b2 + a3 * b5 + a6 * b8,
        a1 * b0 + a4 * b3 + a7 * b6, a1 * b1 + a4 * b4 + a7 * b7, a1 * b2 + a4 * b5 + a7 * b8,
        a2 * b0 + a5 * b3 + a8 * b6, a2 * b1 + a5 * b4 + a8 * b7, a2 * b2 + a5 * b5 + a8 * b8,
    )  # fmt: skip


def mat_mult(a: Mat, b: Mat) -> Mat:
    """a b^T."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (
        a0 * b0 + a1 * b1 + a2 * b2, a0 * b3 + a1 * b4 + a2 * b5, a0 * b6 + a1 * b7 + a2 * b8,
        a3 * b0 + a4 * b1 + a5 * b2, a3 * b3 + a4 * b4 + a5 * b5, a3 * b6 + a4 * b7 + a5 * b8,
        a6 * b0 + a7 * b1 + a8 * b2, a6 * b3 + a7 * b4 + a8 * b5, a6 * b6 + a7 * b7 + a8 * b8,
    )  # fmt: skip


def so3_exp(u: Vec) -> Mat:
    """Rodrigues: exp([u]x)."""
    x, y, z = u
    th2 = x * x + y * y + z * z
    if th2 < 1e-16:
        a, b = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    else:
        th = math.sqrt(th2)
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    return (
        1.0 - b * (y * y + z * z), -a * z + b * x * y, a * y + b * x * z,
        a * z + b * x * y, 1.0 - b * (x * x + z * z), -a * x + b * y * z,
        -a * y + b * x * z, a * x + b * y * z, 1.0 - b * (x * x + y * y),
    )  # fmt: skip


def so3_log(m: Mat) -> Vec:
    """Axis-angle vector of a rotation matrix, robust near 0 and near pi."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m
    c = 0.5 * (m00 + m11 + m22 - 1.0)
    c = 1.0 if c > 1.0 else (-1.0 if c < -1.0 else c)
    vx, vy, vz = m21 - m12, m02 - m20, m10 - m01
    if c > 0.99:
        th = math.acos(c) if c < 1.0 else 0.0
        s2 = vx * vx + vy * vy + vz * vz
        f = 0.5 + s2 / 48.0 if th < 1e-3 else 0.5 * th / math.sin(th)
        return (f * vx, f * vy, f * vz)
    th = math.acos(c)
    if c > -0.99:
        f = 0.5 * th / math.sin(th)
        return (f * vx, f * vy, f * vz)
    w, x, y, z = mat_to_quat(m)
    n = math.sqrt(x * x + y * y + z * z)
    th = 2.0 * math.atan2(n, w)
    return (th * x / n, th * y / n, th * z / n)


def quat_slerp(q0: Quat, q1: Quat, t: float) -> Quat:
    """Slerp from q0 toward q1, on the short arc (hemisphere checked first)."""
    w0, x0, y0, z0 = q0
    w1, x1, y1, z1 = q1
    d = w0 * w1 + x0 * x1 + y0 * y1 + z0 * z1
    if d < 0.0:
        w1, x1, y1, z1, d = -w1, -x1, -y1, -z1, -d
    if d > 0.9995:
        a, b = 1.0 - t, t
    else:
        th = math.acos(d)
        s = math.sin(th)
        a, b = math.sin((1.0 - t) * th) / s, math.sin(t * th) / s
    w, x, y, z = a * w0 + b * w1, a * x0 + b * x1, a * y0 + b * y1, a * z0 + b * z1
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return (w / n, x / n, y / n, z / n)


def frame_from_zx(z: Vec, x: Vec) -> Mat | None:
    """Right-handed frame with columns (x', z × x', z), x' = x projected normal to z."""
    zx, zy, zz = z
    n = math.sqrt(zx * zx + zy * zy + zz * zz)
    if n < 1e-12:
        return None
    zx, zy, zz = zx / n, zy / n, zz / n
    d = x[0] * zx + x[1] * zy + x[2] * zz
    xx, xy, xz = x[0] - d * zx, x[1] - d * zy, x[2] - d * zz
    n = math.sqrt(xx * xx + xy * xy + xz * xz)
    if n < 1e-9:
        return None
    xx, xy, xz = xx / n, xy / n, xz / n
    yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    return (xx, yx, zx, xy, yy, zy, xz, yz, zz)


def rotation_angle(m: Mat) -> float:
    c = 0.5 * (m[0] + m[4] + m[8] - 1.0)
    return math.acos(1.0 if c > 1.0 else (-1.0 if c < -1.0 else c))
