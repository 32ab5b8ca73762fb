"""Where the virtual operator believes each exam point is: what the condition shows, imperfect.

- Baseline: the operator looks at the patient through 2D camera views, so the belief is the
  ground truth seen through a per-operator error (the profile's `baseline_error`): an offset in
  the skin's tangent plane, a depth error along the normal, a tilted normal, and a rib direction
  guessed from the body's lateral axis (the ribs are not seen) and turned by an error.
- Anatomy view: the GUI shows the fitted model's exam points (which carry the fit's own error),
  and the operator aims at them through a smaller error (`anatomy_error`), taking the model's
  rib direction.

The belief is never the source exactly: an offset smaller than `min_belief_error_m` is
stretched to it. Errors are seeded per operator (`seed`) and per point name, so one operator
misjudges a point the same way whatever other points are in the list.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

import numpy as np

from services.geometry import so3
from services.leader.operator_profile import BeliefError, OperatorProfile

Condition = Literal["baseline", "anatomy"]
PATIENT_LEFT = (0.0, -1.0, 0.0)
"""The patient faces the robot (−x): the patient's left is −y of the base frame, the sign of
the model's rib direction on the anterior chest."""


@dataclass(frozen=True)
class BelievedPoint:
    name: str
    position: np.ndarray
    inward_normal: np.ndarray
    """Unit; the probe's z at the believed ideal pose."""
    rib_direction: np.ndarray
    """Unit, normal to `inward_normal`; the probe's x."""

    @cached_property
    def across_ribs(self) -> np.ndarray:
        """The cranio-caudal direction on the skin (probe y): where sweeps go."""
        return np.cross(self.inward_normal, self.rib_direction)

    @cached_property
    def orientation(self) -> so3.Quat:
        return so3.frame(self.inward_normal, self.rib_direction)


def ground_truth_points(arrays: Mapping[str, Any]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """name → (position, inward normal) from a ground-truth anatomy archive's arrays
    (`exam_{name}_position`, `exam_{name}_inward_normal`, as np.load gives them)."""
    points = {}
    for key in arrays:
        if key.startswith("exam_") and key.endswith("_position"):
            name = key[len("exam_") : -len("_position")]
            normal = arrays.get(f"exam_{name}_inward_normal")
            if normal is not None:
                points[name] = (np.asarray(arrays[key], float), np.asarray(normal, float))
    return points


def _unit(v: Sequence[float]) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a / np.linalg.norm(a)


def _tangent_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    seed = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = _unit(np.cross(normal, seed))
    return u, np.cross(normal, u)


def perturb(
    name: str,
    position: Sequence[float],
    inward_normal: Sequence[float],
    rib_direction: Sequence[float],
    error: BeliefError,
    min_error_m: float,
    rng: np.random.Generator,
) -> BelievedPoint:
    """One point seen through `error`."""
    p = np.asarray(position, dtype=float)
    n = _unit(inward_normal)
    u, v = _tangent_basis(n)
    tangential = rng.normal(0.0, error.position_sigma_m, 2)
    offset = tangential[0] * u + tangential[1] * v + rng.normal(0.0, error.depth_sigma_m) * n
    size = float(np.linalg.norm(offset))
    if size < min_error_m:
        direction = offset / size if size > 0.0 else u
        offset = min_error_m * direction
    tilt = rng.normal(0.0, error.tilt_sigma_rad, 2)
    believed_n = np.array(so3.rotate(so3.exp(tilt[0] * u + tilt[1] * v), n))
    x = np.asarray(rib_direction, dtype=float)
    x = x - (x @ believed_n) * believed_n
    x = _unit(x)
    turn = rng.normal(0.0, error.rib_direction_sigma_rad)
    believed_x = np.array(so3.rotate(so3.exp(turn * believed_n), x))
    return BelievedPoint(name, p + offset, believed_n, believed_x)


def _rng(seed: int, condition: Condition, name: str) -> np.random.Generator:
    key = (0 if condition == "baseline" else 1, zlib.crc32(name.encode()))
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


class OperatorBelief:
    """name → BelievedPoint, built for one condition."""

    def __init__(self, points: Iterable[BelievedPoint], condition: Condition) -> None:
        self.points = {p.name: p for p in points}
        self.condition = condition

    def __getitem__(self, name: str) -> BelievedPoint:
        return self.points[name]

    def __contains__(self, name: object) -> bool:
        return name in self.points

    @property
    def names(self) -> list[str]:
        return list(self.points)

    @classmethod
    def baseline(
        cls,
        truth: Mapping[str, tuple[Sequence[float], Sequence[float]]],
        profile: OperatorProfile,
        seed: int,
        patient_left: Sequence[float] = PATIENT_LEFT,
    ) -> OperatorBelief:
        """From the ground truth (name → (position, inward normal)) as seen on camera."""
        points = [
            perturb(
                name,
                position,
                normal,
                patient_left,
                profile.baseline_error,
                profile.min_belief_error_m,
                _rng(seed, "baseline", name),
            )
            for name, (position, normal) in truth.items()
        ]
        return cls(points, "baseline")

    @classmethod
    def anatomy_view(
        cls, exam_points: Iterable[Any], profile: OperatorProfile, seed: int
    ) -> OperatorBelief:
        """From the fitted model's exam points (schemas.ExamPoint: name, position, normal
        (inward), rib_direction) as shown by the GUI."""
        points = [
            perturb(
                e.name,
                e.position,
                e.normal,
                e.rib_direction,
                profile.anatomy_error,
                profile.min_belief_error_m,
                _rng(seed, "anatomy", e.name),
            )
            for e in exam_points
        ]
        return cls(points, "anatomy")
