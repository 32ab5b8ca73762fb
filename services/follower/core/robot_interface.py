"""What the follower needs from a robot arm, simulated or real.

`SimRobot` (MuJoCo) implements it; a real LBR iiwa driver would be another class with the
same methods over KUKA FRI in torque mode: `read_state` returns the FRI monitoring message
(measured q, commanded/measured torques, time stamp), `command_torque` fills the FRI command
(the additional torque on top of KUKA's own gravity compensation, so that driver subtracts
g(q) from what the controller sends), `step` blocks until the next FRI cycle. Nothing above
this interface knows which one it talks to.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(slots=True)
class RobotState:
    time_s: float
    """Robot-side time (simulation time, or the FRI time stamp)."""
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    """Joint torques applied over the last period (N·m)."""
    wrench: np.ndarray | None
    """External wrench at the TCP from a flange F/T sensor, base frame, [f; m], tool weight
    removed; None for an arm without one (use the momentum observer)."""


@runtime_checkable
class RobotInterface(Protocol):
    n_joints: int
    control_period_s: float

    def read_state(self) -> RobotState:
        """The latest measured state (no side effects)."""
        ...

    def command_torque(self, tau: np.ndarray) -> None:
        """Joint torques to apply from now until the next step (N·m, full torque incl. g)."""
        ...

    def step(self) -> None:
        """Advance one control period: the simulation integrates, a real driver waits."""
        ...
