"""One follower control cycle, composed from the pure pieces; the Zenoh site calls this.

    commands ─► SafetyGate ─► ApproachLimiter ─► reference filter (VF slot)
             ─► ReferenceValidator (again) ─► CartesianImpedanceController ─► RobotInterface
                                   MomentumObserver (wrench when the arm has no F/T sensor)

No clock and no I/O: `cycle(now_ns, commands, estop)` takes the follower's monotonic time
and the commands received since the last cycle with their receive times, and returns
everything FollowerState needs. The site owns timing, transport and publishing.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from schemas.follower_state import FollowerMode, LinkQuality
from services.follower.control.impedance_controller import (
    CartesianImpedanceController,
    ControlOutput,
    ImpedanceParameters,
)
from services.follower.control.robot_model import RobotDynamics, RobotModel
from services.follower.control.wrench_estimator import MomentumObserver
from services.follower.core.approach_limiter import ApproachLimiter, ApproachLimits
from services.follower.core.reference_validation import ReferenceValidator
from services.follower.core.robot_interface import RobotInterface
from services.follower.core.safety_gate import SafetyConfig, SafetyGate, Transition
from services.geometry.so3 import Quat, from_matrix_array
from services.geometry.so3_kernel import to_matrix_into


class ReferenceFilter(Protocol):
    """The virtual-fixture slot: safe reference in, constrained reference out.

    `now_ns` is the cycle's time (the filter owns no clock); `dynamics` the arm's state.
    `fixture_slot.FixtureSlot` is the one that holds services.vf's fixtures."""

    def __call__(
        self,
        position: np.ndarray,
        orientation: Quat,
        dynamics: RobotDynamics,
        now_ns: int,
    ) -> tuple[np.ndarray, Quat]: ...


def identity_filter(
    position: np.ndarray, orientation: Quat, dynamics: RobotDynamics, now_ns: int
) -> tuple[np.ndarray, Quat]:
    return position, orientation


@dataclass(frozen=True)
class FollowerCoreConfig:
    impedance: ImpedanceParameters = field(default_factory=ImpedanceParameters)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    approach: ApproachLimits = field(default_factory=ApproachLimits)
    observer_gain: float = 100.0
    fault_after_rejections: int = 20
    """Consecutive controller-input rejections (≈ 20 ms) that turn into a fault."""


@dataclass(slots=True)
class CycleResult:
    mode: FollowerMode
    link_quality: LinkQuality
    transitions: list[Transition]
    dropped: list[str]
    time_s: float
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    tcp_position: np.ndarray
    tcp_orientation: Quat
    wrench: np.ndarray
    """External wrench at the TCP, base frame: the F/T sensor's, else the observer's."""
    estimated_wrench: np.ndarray
    reference_position: tuple[float, float, float]
    reference_orientation: Quat
    constrained_position: np.ndarray
    constrained_orientation: Quat
    control: ControlOutput

    def follower_state_fields(self) -> dict[str, Any]:
        """Keyword arguments of schemas.FollowerState (add epoch, seq, send time, echo)."""
        return {
            "q": self.q.tolist(),
            "dq": self.dq.tolist(),
            "tau": self.control.torque.tolist(),
            "tcp_position": tuple(self.tcp_position.tolist()),
            "tcp_orientation": self.tcp_orientation,
            "wrench": tuple(self.wrench.tolist()),
            "reference_position": self.reference_position,
            "reference_orientation": self.reference_orientation,
            "constrained_position": tuple(float(v) for v in self.constrained_position),
            "constrained_orientation": self.constrained_orientation,
            "mode": self.mode,
            "link_quality": self.link_quality,
        }


class FollowerCore:
    """The follower's per-cycle pipeline over any `RobotInterface`."""

    def __init__(
        self,
        robot: RobotInterface,
        model: RobotModel | None = None,
        config: FollowerCoreConfig | None = None,
        reference_filter: ReferenceFilter = identity_filter,
        skin_distance: Callable[[np.ndarray], float] | None = None,
        skin_normal: Callable[[np.ndarray], np.ndarray] | None = None,
        follower_epoch: int | None = None,
    ) -> None:
        """`skin_distance(p)`: height of a base-frame point above the skin (the fitted
        model on a real site; the simulation may pass its skin). None: unknown, so the
        approach limiter assumes contact and moves at `contact_speed`.
        `skin_normal(p)`: outward skin normal under p; with it only the approach is slowed
        and sliding along the skin keeps `free_speed`.
        `follower_epoch`: the epoch this follower publishes FollowerState with, so that RTT
        samples come only from echoes of our own states."""
        self.robot = robot
        self.model = model or RobotModel()
        self.config = config or FollowerCoreConfig()
        self.reference_filter = reference_filter
        self.skin_distance = skin_distance
        self.skin_normal = skin_normal
        self.controller = CartesianImpedanceController.for_model(self.model, self.config.impedance)
        self.observer = MomentumObserver(
            self.model.n_joints, self.config.observer_gain, robot.control_period_s
        )
        state = robot.read_state()
        position, rotation = self.model.tcp_pose(state.q)
        orientation = from_matrix_array(rotation)
        to_matrix_into(*orientation, np.empty((3, 3)))  # compile/load before the loop
        self.gate = SafetyGate(position, orientation, self.config.safety, follower_epoch)
        self.validator = ReferenceValidator(position, orientation, self.config.safety.reference)
        self.limiter = ApproachLimiter(
            position, orientation, self.config.approach, robot.control_period_s
        )
        self._rejections_in_a_row = 0

    def cycle(
        self,
        now_ns: int,
        commands: Iterable[tuple[Any, int]] = (),
        estop: bool = False,
        step_robot: bool = True,
    ) -> CycleResult:
        """One control period. `commands`: (decoded LeaderCommand, receive_ns) pairs."""
        state = self.robot.read_state()
        dynamics = self.model.compute(state.q, state.dq)
        tcp_orientation = from_matrix_array(dynamics.tcp_rotation)
        for command, receive_ns in commands:
            self.gate.receive(command, receive_ns)
        gate = self.gate.step(now_ns, dynamics.tcp_position, tcp_orientation, estop)
        transitions = gate.transitions
        if transitions and any(t.mode in ("estop", "fault") for t in transitions):
            # stop at once: no rate limiting between the frozen reference and the arm
            self.validator.reset(gate.position, gate.orientation)
            self.limiter.reset(np.array(gate.position), gate.orientation)
            reset_filter = getattr(self.reference_filter, "reset", None)
            if reset_filter is not None:  # e.g. the fixtures' own constrained pose
                reset_filter(np.array(gate.position), gate.orientation)
        # The approach limiter acts on the fixtures' input, not their output: what the
        # fixtures return reaches the controller unchanged (but validated), so no rate
        # limiter can cut a corner of the path they found around a rib.
        distance = 0.0 if self.skin_distance is None else self.skin_distance(dynamics.tcp_position)
        normal = None if self.skin_normal is None else self.skin_normal(dynamics.tcp_position)
        limited_p, limited_q = self.limiter.step(gate.position, gate.orientation, distance, normal)
        filtered_p, filtered_q = self.reference_filter(
            np.asarray(limited_p, dtype=float), limited_q, dynamics, now_ns
        )
        check = self.validator(filtered_p, filtered_q)
        self._rejections_in_a_row = 0 if check.ok else self._rejections_in_a_row + 1
        if self._rejections_in_a_row >= self.config.fault_after_rejections:
            reason = f"controller_input_{check.reason}"
            transitions = [*transitions, self.gate.fault(now_ns, reason)]
            self._rejections_in_a_row = 0
        position, orientation = check.position, check.orientation
        reference_rotation = np.empty((3, 3))  # to_matrix, compiled: ~1 µs instead of 5
        to_matrix_into(*orientation, reference_rotation)
        control = self.controller.compute(dynamics, position, reference_rotation)
        self.observer.update(dynamics, control.torque)
        estimated = self.observer.tcp_wrench(dynamics)
        self.robot.command_torque(control.torque)
        if step_robot:
            self.robot.step()
        return CycleResult(
            mode=self.gate.mode,
            link_quality=gate.link_quality,
            transitions=transitions,
            dropped=gate.dropped,
            time_s=state.time_s,
            q=state.q,
            dq=state.dq,
            tau=state.tau,
            tcp_position=dynamics.tcp_position,
            tcp_orientation=tcp_orientation,
            wrench=estimated if state.wrench is None else state.wrench,
            estimated_wrench=estimated,
            reference_position=gate.position,
            reference_orientation=gate.orientation,
            constrained_position=position,
            constrained_orientation=orientation,
            control=control,
        )
