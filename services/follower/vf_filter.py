"""services.vf's virtual fixtures in FollowerCore's reference-filter slot.

Duck-typed on purpose: anything with `step(position, orientation, t_s) -> result` (result
with `.position` and `.orientation`, w-x-y-z) and `reset(position, orientation)` fits, so
this module does not import services.vf and the follower runs without it. The last result
is kept for the site to publish (`follower/vf`: status, cue wrench).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from services.follower.robot_model import RobotDynamics
from services.follower.rotations import Quaternion


class Fixtures(Protocol):
    def step(self, ref_position: Any, ref_orientation: Any, t: float) -> Any: ...

    def reset(self, position: Any, orientation: Any) -> None: ...


class VirtualFixtureFilter:
    """Constrains the safe reference with the fixtures; the controller-input validation
    still runs on what comes out."""

    def __init__(self, fixtures: Fixtures) -> None:
        self.fixtures = fixtures
        self.last: Any = None

    def reset(self, position: np.ndarray, orientation: Quaternion) -> None:
        """Constrained pose := this pose (after an e-stop, a fault or a new model)."""
        self.fixtures.reset(tuple(float(v) for v in position), tuple(orientation))
        self.last = None

    def __call__(
        self,
        position: np.ndarray,
        orientation: Quaternion,
        dynamics: RobotDynamics,
        now_ns: int,
    ) -> tuple[np.ndarray, Quaternion]:
        result = self.fixtures.step(
            (float(position[0]), float(position[1]), float(position[2])),
            tuple(orientation),
            now_ns * 1e-9,
        )
        self.last = result
        return np.asarray(result.position, dtype=float), tuple(result.orientation)
