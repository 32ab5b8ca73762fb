"""Every numba twin in `so3_kernel` against the plain `so3` function it is compiled from:
the same floats to the last bit, near 0 and near π too (where the logs switch forms), so a
Python caller and a compiled kernel never disagree about a rotation."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pinocchio as pin

from services.geometry import so3, so3_kernel


def _rotation_vectors(rng: np.random.Generator) -> list[tuple[float, float, float]]:
    axes = rng.normal(size=(60, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate(
        [
            rng.uniform(0.0, math.pi, 30),  # anywhere
            10.0 ** rng.uniform(-12, -2, 10),  # the series near 0
            math.pi - 10.0 ** rng.uniform(-12, -2, 10),  # the near-π forms
            [0.0, math.pi, 1e-6, math.pi - 1e-6, 0.5, 2.5, 3.0, 1e-9, 0.995, 3.14],
        ]
    )
    return [tuple((axis * angle).tolist()) for axis, angle in zip(axes, angles, strict=True)]


def test_every_twin_is_its_plain_function_to_the_bit():
    rng = np.random.default_rng(18)
    vectors = _rotation_vectors(rng)
    quats = [so3.exp(v) for v in vectors]
    matrices = [so3.to_matrix(q) for q in quats]
    arrays = [np.ascontiguousarray(so3.to_matrix_array(q)) for q in quats]
    # slightly non-orthonormal products, as the impedance law's R_ref Rᵀ of rounded rotations
    products = [so3.matrix_times_transpose(a, b) for a, b in pairwise(matrices)]
    cases = {
        "to_matrix": [(q,) for q in quats],
        "from_matrix": [(m,) for m in matrices + products],
        "matrix_compose": list(pairwise(matrices)),
        "transpose": [(m,) for m in matrices],
        "matrix_transpose_times": list(pairwise(matrices)),
        "matrix_times_transpose": list(pairwise(matrices)),
        "matrix_exp": [(v,) for v in vectors],
        "matrix_log": [(m,) for m in matrices + products],
        "matrix_log_pinocchio": [(m,) for m in matrices + products],
    }
    checked = 0
    for name, arguments in cases.items():
        plain, twin = getattr(so3, name), getattr(so3_kernel, name)
        for args in arguments:
            expected, got = plain(*args), twin(*args)
            assert np.array_equal(np.asarray(got), np.asarray(expected)), (name, args)
            checked += 1
    for q, m, a in zip(quats, matrices, arrays, strict=True):  # the two array adapters
        out = np.full((3, 3), np.nan)
        so3_kernel.to_matrix_into(*q, out)
        assert np.array_equal(out, np.reshape(m, (3, 3)))
        assert so3_kernel.matrix_of(a) == m
    assert checked > 600


def test_pinocchio_log_is_pinocchios_also_near_0_and_pi():
    """`matrix_log_pinocchio` (the impedance law's) agrees with `pin.log3` where it switches
    to its series and to the diagonal."""
    for v in [
        (0.0, 0.0, 0.0),
        (1e-9, -2e-9, 3e-9),
        (0.3, -0.2, 0.1),
        (np.pi - 1e-7, 0.0, 0.0),
        (0.0, 0.0, np.pi),
        tuple(np.array([1.0, -1.0, 1.0]) / np.sqrt(3.0) * (np.pi - 1e-4)),
        (0.0, -(np.pi - 1e-9), 0.0),
    ]:
        rotation = pin.exp3(np.array(v))
        expected = pin.log3(rotation)
        got = so3.matrix_log_pinocchio(tuple(rotation.ravel().tolist()))
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)
