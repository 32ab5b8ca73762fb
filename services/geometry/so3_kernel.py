"""numba twins of the `so3` helpers that a compiled 1 kHz kernel calls.

Each twin is `so3`'s own function compiled from its source (one definition, the same
operations in the same order, so the same rounding), its calls to other `so3` helpers
resolved to their twins; the Python function stays as it is for Python callers. A test
checks every twin against it. Two array adapters serve the follower's kernels, which hold
3×3 arrays: `matrix_of` (array → `so3.Matrix`) and `to_matrix_into` (quaternion → array:
building a 3×3 array from nine Python floats costs ~4 µs).

Used by the orientation fixture (`services.vf.orientation_kernel`: products, exp, log) and
the impedance law (`services.follower.control.impedance_kernel`: a bᵀ and Pinocchio's log).
numba's on-disk cache checks only a kernel's own source file: after editing `so3`, delete
the `__pycache__` folders of those two modules (or touch them) so that their kernels are
compiled again with the new twins.
"""

from __future__ import annotations

import types
from collections.abc import Callable

import numpy as np
from numba import njit

from services.geometry import so3


def _compiled(fn: Callable, **resolve: Callable) -> Callable:
    """numba-compile a plain-float helper of `so3` (the globals named in `resolve` replaced
    by compiled helpers), leaving the Python one as it is."""
    g = dict(fn.__globals__)
    g.update(resolve)
    clone = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__module__, clone.__qualname__ = fn.__module__, fn.__qualname__
    return njit(cache=True, nogil=True)(clone)


to_matrix = _compiled(so3.to_matrix)
from_matrix = _compiled(so3.from_matrix)
matrix_compose = _compiled(so3.matrix_compose)
transpose = _compiled(so3.transpose)
_products = {"matrix_compose": matrix_compose, "transpose": transpose}
matrix_transpose_times = _compiled(so3.matrix_transpose_times, **_products)
matrix_times_transpose = _compiled(so3.matrix_times_transpose, **_products)
matrix_exp = _compiled(so3.matrix_exp)
matrix_log = _compiled(so3.matrix_log, from_matrix=from_matrix)
matrix_log_pinocchio = _compiled(so3.matrix_log_pinocchio)


@njit(cache=True, nogil=True)
def matrix_of(a: np.ndarray) -> so3.Matrix:
    """The row-major 9-tuple of a 3×3 array."""
    return (a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], a[2, 0], a[2, 1], a[2, 2])


@njit(cache=True, nogil=True)
def to_matrix_into(w: float, x: float, y: float, z: float, out: np.ndarray) -> None:
    """`so3.to_matrix((w, x, y, z))` into the 3×3 array `out`."""
    m = to_matrix((w, x, y, z))
    out[0, 0], out[0, 1], out[0, 2] = m[0], m[1], m[2]
    out[1, 0], out[1, 1], out[1, 2] = m[3], m[4], m[5]
    out[2, 0], out[2, 1], out[2, 2] = m[6], m[7], m[8]


def warm_up() -> None:
    """Compile (or load from numba's cache) every twin with the types the kernels use."""
    eye = so3.IDENTITY_MATRIX
    out = np.empty((3, 3))
    to_matrix_into(1.0, 0.0, 0.0, 0.0, out)
    m = matrix_of(out)
    matrix_compose(eye, matrix_exp((0.0, 0.0, 0.0)))
    matrix_log(matrix_transpose_times(eye, m))
    matrix_log_pinocchio(matrix_times_transpose(eye, m))
