"""SO(3), the one home of rotations: unit quaternions and rotation matrices.

The type is plain data, so that the 1 kHz loops pay no object or numpy overhead (a numpy
call on a 3- or 4-vector costs about a microsecond, `np.cross` alone several; a Python float
operation tens of nanoseconds):

- `Quat`: a unit quaternion (w, x, y, z), the wire's order. Any sequence of four floats goes
  in, tuples come out; q and −q are the same rotation, `unit` picks the one with w ≥ 0.
- `Matrix`: a rotation matrix as a row-major 9-tuple (m00, m01, m02, m10, …, m22);
  `to_matrix_array` and `from_matrix_array` convert to and from 3×3 numpy arrays.
- `Vec3` rotation vectors (axis × angle) are the tangent space: `exp` and `log`
  (`matrix_exp` and `matrix_log` for matrices, `log_path` for an (N, 4) array of samples).

Products are named for what they compute: `compose(a, b)` = a ⊗ b, the rotation b followed
by a (R(a) R(b)), so a base-frame rotation vector ω turns q by `compose(exp(ω), q)`; for
matrices `matrix_compose(a, b)` = a b, `matrix_transpose_times(a, b)` = aᵀ b and
`matrix_times_transpose(a, b)` = a bᵀ (both `matrix_compose` with one `transpose`).

Two callers that need the same rotation but round it differently keep their own arithmetic
here under its own name: `to_matrix` (a unit q) and `to_matrix_normalising` (any q, scaled
by 2/‖q‖², the fixtures'), `matrix_log` (the fixtures') and `matrix_log_pinocchio` (the
impedance law's, as Pinocchio's `log3`). Both sides are closed 1 kHz loops, where one ulp of
difference changes a seeded study's exam times.

The numba twins of the helpers a compiled kernel calls are `so3_kernel`'s, compiled from
these very functions; the differentiable exponential of the body fit is `so3_torch`'s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]
Matrix = tuple[float, float, float, float, float, float, float, float, float]

IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)
IDENTITY_MATRIX: Matrix = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)

EPS = float(np.finfo(float).eps)
LOG3_PRECISION = EPS ** (1.0 / 3.0)
"""Where Pinocchio's log3 switches to its series and near-π forms (its precision<2>)."""


# -- quaternions ------------------------------------------------------------------------------


def norm(q: Sequence[float]) -> float:
    return math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


def normalise(q: Sequence[float]) -> Quat:
    """q / ‖q‖, its sign kept."""
    n = norm(q)
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def unit(q: Sequence[float]) -> Quat:
    """q / ‖q‖ with w ≥ 0 (the one of ±q), as Python floats; ValueError for a zero or
    non-finite q."""
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 0.0 or not math.isfinite(n):
        raise ValueError("a zero or non-finite quaternion")
    if w < 0.0:
        n = -n
    return (float(w / n), float(x / n), float(y / n), float(z / n))


def compose(a: Sequence[float], b: Sequence[float]) -> Quat:
    """a ⊗ b: the rotation b, then a."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def inverse(q: Sequence[float]) -> Quat:
    """The conjugate: the inverse of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


def rotate(q: Sequence[float], v: Sequence[float]) -> Vec3:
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


def z_axis(q: Sequence[float]) -> Vec3:
    """R(q) [0, 0, 1], the third column of `to_matrix(q)`: the probe's axis for a TCP
    orientation."""
    w, x, y, z = q
    return (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))


def exp(v: Sequence[float]) -> Quat:
    """The rotation of rotation vector v (axis × angle)."""
    x, y, z = v
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return unit((1.0, 0.5 * x, 0.5 * y, 0.5 * z))
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), s * x, s * y, s * z)


def log(q: Sequence[float]) -> Vec3:
    """Axis × angle of the shorter of the two rotations q and −q stand for."""
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    k = 2.0 * math.atan2(s, w) / s
    return (k * x, k * y, k * z)


def error_rotvec(target: Sequence[float], current: Sequence[float]) -> Vec3:
    """The base-frame rotation vector that takes `current` to `target`."""
    return log(compose(target, inverse(current)))


def angle_between(a: Sequence[float], b: Sequence[float]) -> float:
    """Rotation angle (rad, in [0, π]) between two unit quaternions."""
    dot = abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
    return 2.0 * math.acos(min(1.0, dot))


def slerp(q0: Sequence[float], q1: Sequence[float], t: float) -> Quat:
    """Slerp from q0 toward q1 by the fraction t, on the short arc (the hemisphere checked
    first); normalised linear interpolation within 0.9995 of each other."""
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


def step_toward(
    current: Sequence[float], target: Sequence[float], max_angle: float
) -> tuple[Quat, bool]:
    """Rotate `current` toward `target` by at most `max_angle` (along the geodesic).
    Returns (q, limited)."""
    e = compose(target, inverse(current))
    if e[0] < 0.0:
        e = (-e[0], -e[1], -e[2], -e[3])
    s = math.sqrt(e[1] * e[1] + e[2] * e[2] + e[3] * e[3])
    angle = 2.0 * math.atan2(s, e[0])
    if angle <= max_angle or s < 1e-12:
        return (float(target[0]), float(target[1]), float(target[2]), float(target[3])), False
    half = 0.5 * max_angle
    k = math.sin(half) / s
    step = (math.cos(half), e[1] * k, e[2] * k, e[3] * k)
    return normalise(compose(step, current)), True


# -- quaternions and matrices -----------------------------------------------------------------


def to_matrix(q: Sequence[float]) -> Matrix:
    """R(q) of a unit quaternion."""
    w, x, y, z = q
    return (
        1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
        2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
        2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y),
    )  # fmt: skip


def to_matrix_normalising(q: Sequence[float]) -> Matrix:
    """R(q / ‖q‖) of any nonzero quaternion (products scaled by 2/‖q‖²); the fixtures'."""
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


def from_matrix(m: Sequence[float]) -> Quat:
    """The unit quaternion (w ≥ 0) of a row-major rotation matrix, by Shepperd's method."""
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


def log_path(quats: np.ndarray) -> np.ndarray:
    """Rotation vectors (N, 3) of a sampled path of quaternions (N, 4), each normalised and
    its sign chosen continuous with the one before, so that a path through a half turn does
    not jump (its angles may then exceed π): for plotting an orientation over time."""
    q = np.array(quats, dtype=np.float64, copy=True)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    for i in range(1, len(q)):
        if q[i] @ q[i - 1] < 0:
            q[i] = -q[i]
    w = np.clip(q[:, 0], -1.0, 1.0)
    v = q[:, 1:]
    s = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(s, w)
    f = np.where(s > 1e-12, angle / np.maximum(s, 1e-12), 2.0)
    return v * f[:, None]


def to_matrix_array(q: Sequence[float]) -> np.ndarray:
    """`to_matrix` as a 3×3 array."""
    return np.array(to_matrix(q)).reshape(3, 3)


def from_matrix_array(r: np.ndarray) -> Quat:
    """`from_matrix` of a 3×3 array."""
    return from_matrix(np.asarray(r, dtype=float).ravel().tolist())


# -- matrices ---------------------------------------------------------------------------------


def matrix_compose(a: Matrix, b: Matrix) -> Matrix:
    """a b."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (
        a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
        a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
        a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8,
    )  # fmt: skip


def transpose(m: Matrix) -> Matrix:
    """mᵀ: the inverse of a rotation matrix."""
    m0, m1, m2, m3, m4, m5, m6, m7, m8 = m
    return (m0, m3, m6, m1, m4, m7, m2, m5, m8)


def matrix_transpose_times(a: Matrix, b: Matrix) -> Matrix:
    """aᵀ b: b seen from a's frame."""
    return matrix_compose(transpose(a), b)


def matrix_times_transpose(a: Matrix, b: Matrix) -> Matrix:
    """a bᵀ: the base-frame rotation from b to a."""
    return matrix_compose(a, transpose(b))


def matrix_exp(u: Sequence[float]) -> Matrix:
    """exp([u]×), Rodrigues' formula (a series near zero)."""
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


def matrix_log(m: Matrix) -> Vec3:
    """The rotation vector of a rotation matrix: from the trace's arccosine, a series near
    0, and through the quaternion near π."""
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
    w, x, y, z = from_matrix(m)
    n = math.sqrt(x * x + y * y + z * z)
    th = 2.0 * math.atan2(n, w)
    return (th * x / n, th * y / n, th * z / n)


def matrix_log_pinocchio(r: Matrix) -> Vec3:
    """The rotation vector of a rotation matrix by Pinocchio's `log3` conventions: the
    matrix re-orthonormalised first (columns 0 and 1 normalised, 2 = 0 × 1, 0 = 1 × 2), a
    series below `LOG3_PRECISION`, and near π the axis from the largest 2 R_ii − tr + 1."""
    r00, r01, _, r10, r11, _, r20, r21, _ = r  # the third column is rebuilt
    n0 = math.sqrt(r00 * r00 + r10 * r10 + r20 * r20)
    n1 = math.sqrt(r01 * r01 + r11 * r11 + r21 * r21)
    a0, a1, a2 = r00 / n0, r10 / n0, r20 / n0
    b0, b1, b2 = r01 / n1, r11 / n1, r21 / n1
    c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    a0, a1, a2 = b1 * c2 - b2 * c1, b2 * c0 - b0 * c2, b0 * c1 - b1 * c0
    tr = a0 + b1 + c2  # of the re-orthonormalised matrix, columns a, b, c
    cos_value = 0.5 * (tr - 1.0)
    prec = LOG3_PRECISION
    if cos_value >= -1.0 + prec:
        ux, uy, uz = 0.5 * (b2 - c1), 0.5 * (c0 - a2), 0.5 * (a1 - b0)
        expansion = math.sqrt(2.0 * (1.0 - cos_value) + EPS * EPS)
        if tr > 3.0 - prec:
            theta = expansion
        elif tr >= -1.0 + prec:
            theta = math.acos(cos_value)
        else:
            theta = math.pi - expansion
        if theta >= prec:
            t = theta / math.sin(theta)
        else:
            n2 = ux * ux + uy * uy + uz * uz
            t = 1.0 + n2 / 6.0 + n2 * n2 * 3.0 / 40.0
        return (t * ux, t * uy, t * uz)
    m = (a0, b0, c0, a1, b1, c1, a2, b2, c2)
    v0, v1, v2 = 2.0 * a0 - tr + 1.0, 2.0 * b1 - tr + 1.0, 2.0 * c2 - tr + 1.0
    if v0 >= v1:
        i0, val = (0, v0) if v0 >= v2 else (2, v2)
    else:
        i0, val = (1, v1) if v1 >= v2 else (2, v2)
    i1, i2 = (i0 + 1) % 3, (i0 + 2) % 3
    m21, m12 = m[3 * i2 + i1], m[3 * i1 + i2]  # in the axes i0, i1, i2
    s = math.sqrt(val + EPS + EPS * EPS) * (1.0 if m21 >= m12 else -1.0)
    e0 = 0.5 * s
    e1 = (m[3 * i1 + i0] + m[3 * i0 + i1]) / (2.0 * s)
    e2 = (m[3 * i2 + i0] + m[3 * i0 + i2]) / (2.0 * s)
    w = (m21 - m12) / (2.0 * s)
    if i0 == 0:
        ax, ay, az = e0, e1, e2
    elif i0 == 1:
        ax, ay, az = e2, e0, e1
    else:
        ax, ay, az = e1, e2, e0
    n = math.sqrt(ax * ax + ay * ay + az * az)
    theta = 2.0 * math.atan2(n, w)
    return (theta * ax / n, theta * ay / n, theta * az / n)


# -- frames -----------------------------------------------------------------------------------


def frame_matrix(z: Sequence[float], x_hint: Sequence[float]) -> Matrix | None:
    """The right-handed frame with columns (x, z × x, z): z along `z`, x = `x_hint` made
    normal to it. None where z is zero or the hint along it."""
    zx, zy, zz = z
    n = math.sqrt(zx * zx + zy * zy + zz * zz)
    if n < 1e-12:
        return None
    zx, zy, zz = zx / n, zy / n, zz / n
    d = x_hint[0] * zx + x_hint[1] * zy + x_hint[2] * zz
    xx, xy, xz = x_hint[0] - d * zx, x_hint[1] - d * zy, x_hint[2] - d * zz
    n = math.sqrt(xx * xx + xy * xy + xz * xz)
    if n < 1e-9:
        return None
    xx, xy, xz = xx / n, xy / n, xz / n
    yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    return (xx, yx, zx, xy, yy, zy, xz, yz, zz)


def frame(z: Sequence[float], x_hint: Sequence[float]) -> Quat:
    """The orientation of `frame_matrix(z, x_hint)`; where the hint is along z, an x normal
    to z and to the base's x (or y) axis. ValueError for a zero or non-finite z."""
    z = (float(z[0]), float(z[1]), float(z[2]))
    m = frame_matrix(z, (float(x_hint[0]), float(x_hint[1]), float(x_hint[2])))
    if m is None:
        n = math.sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2])
        if n > 0.0:
            zx, zy, zz = z[0] / n, z[1] / n, z[2] / n
            ox, oy = (1.0, 0.0) if abs(zx) < 0.9 else (0.0, 1.0)
            m = frame_matrix(z, (-zz * oy, zz * ox, zx * oy - zy * ox))  # z × (ox, oy, 0)
    q = from_matrix(m) if m is not None else (math.nan,) * 4
    if not math.isfinite(q[0] + q[1] + q[2] + q[3]):
        raise ValueError("a zero or non-finite z axis")
    return q  # type: ignore[return-value]
