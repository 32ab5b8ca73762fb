"""A virtual clinician holding the leader device: the `LeaderDevice` for unattended studies.

Per exam point the operator
  approach  reaches (minimum jerk) a standoff above the point it believes in, probe along the
            believed inward normal, lifting off first if the probe is on the skin;
  descend   presses along the normal until the contact force reaches the profile's target;
  hold      keeps that force and looks at the image: still while it is valid;
  search    slides across the ribs (and turns the probe about its axis) when the image is
            shadowed, rocks it level when it is tilted;
  retract   lifts off along the normal and goes `idle`.
The pose it means (the intent, base frame) goes through the inverse workspace mapping to the
device, plus slow drift; the hand (a mass-spring-damper, `hand_model`) follows the intent, is
pushed by the wrench the leader renders and by its own tremor force, and the device reads the
hand through the forward mapping. The rendered forces and cues therefore really move it.

Who calls what:
- the leader site, every cycle: `read(t)`, then `render(wrench, t)` with the ForceRenderer's
  output; `align(tcp)` on a follower's first state (this also stops any point: the index
  changed); `observe_state(tcp_position, tcp_orientation, wrench)` with each FollowerState
  (the measured contact force the operator presses to: as if read off the GUI's force gauge;
  without it, the force is what the hand feels from `render`); `observe_ultrasound(frame)`
  with each UltrasoundFrame;
- the exam runner, on events: `start_point(name)`, `retract()`, `stop()`; it reads `state`,
  `current_point`, `contact_force_n`.
Commands take effect at the next `read`. Everything random comes from `seed`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from services.geometry import so3
from services.leader.device import DeviceReading
from services.leader.hand_drift import HandDrift
from services.leader.hand_model import HandModel
from services.leader.hand_tremor import HandTremor
from services.leader.image_search import ImageSearch
from services.leader.minimum_jerk import MinimumJerkMove, move_duration
from services.leader.operator_belief import BelievedPoint, OperatorBelief
from services.leader.operator_profile import OperatorProfile, load_profile
from services.leader.press_to_force import PressToForce
from services.leader.workspace_mapping import WorkspaceMapping

State = Literal["idle", "approach", "descend", "hold", "search", "retract"]
ON_SKIN: tuple[State, ...] = ("descend", "hold", "search")


def _tuple(a: np.ndarray) -> tuple[float, ...]:
    return tuple(float(v) for v in a)


class VirtualOperator:
    def __init__(
        self,
        belief: OperatorBelief,
        profile: OperatorProfile | str = "expert",
        seed: int = 0,
        mapping: WorkspaceMapping | None = None,
        hand_position: Sequence[float] = (0.0, 0.0, 0.0),
        hand_orientation: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
        name: str = "virtual-operator",
    ) -> None:
        """`hand_position/orientation`: where the hand holds the device at rest (device
        frame); `align` indexes that on the robot's TCP."""
        self.name = name
        self.belief = belief
        self.profile = profile if isinstance(profile, OperatorProfile) else load_profile(profile)
        self.mapping = mapping or WorkspaceMapping()
        self.seed = seed
        tremor_rng, drift_rng = (
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)
        )
        p = self.profile
        self.hand = HandModel(p.hand, hand_position, hand_orientation)
        self.tremor = HandTremor(p.tremor_rms_m, p.tremor_band_hz, p.hand, tremor_rng)
        self.drift = HandDrift(p.drift_std_m, p.drift_time_constant_s, drift_rng)
        self._aligned = False
        self._t0: float | None = None
        self._t_last: float | None = None
        self._rendered = np.zeros(6)
        self._measured_force: float | None = None
        self._tcp_axis: np.ndarray | None = None
        self._tilt_sign = 1.0
        self._state: State = "idle"
        self._point: BelievedPoint | None = None
        self._pending: tuple[str, str | None] | None = None
        self._moves: list[MinimumJerkMove] = []
        self._press: PressToForce | None = None
        self._search: ImageSearch | None = None
        self._pending_frames: list[Any] = []
        self.intent_position, self.intent_orientation = self.mapping.to_robot(
            self.hand.position, self.hand.orientation
        )

    # -- what the exam runner calls -------------------------------------------------------
    def start_point(self, name: str) -> None:
        """Go to the named exam point, press, hold, search (from the next `read`)."""
        if name not in self.belief:
            raise KeyError(f"no belief about exam point {name!r}: {self.belief.names}")
        self._pending = ("start", name)

    def retract(self) -> None:
        """Lift off along the current point's normal, then idle."""
        self._pending = ("retract", None)

    def stop(self) -> None:
        """Stay where the intent is now, idle."""
        self._pending = ("stop", None)

    @property
    def state(self) -> State:
        return self._state

    @property
    def current_point(self) -> str | None:
        return None if self._point is None else self._point.name

    @property
    def contact_force_n(self) -> float:
        """The contact force the operator perceives, along the probe's axis (N)."""
        if self._measured_force is not None:
            return self._measured_force
        axis = self._point.inward_normal if self._point is not None else self._tcp_axis
        if axis is None:
            return 0.0
        return float(-(self._rendered[:3] @ self.mapping.vector_to_device(axis)))

    # -- what the site calls --------------------------------------------------------------
    def observe_state(
        self,
        tcp_position: Sequence[float],
        tcp_orientation: Sequence[float],
        wrench: Sequence[float],
    ) -> None:
        """The follower's TCP pose and measured external wrench (base frame). The skin pushes
        the probe back along −z, so the contact force is −f · z_tcp."""
        axis = np.array(so3.z_axis(so3.unit(tcp_orientation)))
        self._tcp_axis = axis
        self._measured_force = float(-(np.asarray(wrench[:3], dtype=float) @ axis))

    def observe_ultrasound(self, frame: Any) -> None:
        """An UltrasoundFrame (or anything with in_contact, pleura_visible_fraction,
        pleura_tilt_rad, valid); looked at on the next `read`."""
        self._pending_frames.append(frame)

    def align(self, position: Sequence[float], orientation: Sequence[float]) -> None:
        self.mapping.index(position, orientation, self.hand.position, self.hand.orientation)
        self.intent_position = np.asarray(position, dtype=float).copy()
        self.intent_orientation = so3.unit(orientation)
        self._enter("idle")
        self._point = None
        self._aligned = True

    def render(self, wrench: tuple[float, ...], t_ns: int) -> None:
        """The wrench the leader renders (base frame); it pushes the hand from now on."""
        self._rendered = self.mapping.wrench_to_device(wrench)

    def read(self, t_ns: int) -> DeviceReading:
        t = t_ns / 1e9
        if self._t0 is None:
            self._t0 = t
        dt = 0.0 if self._t_last is None else max(0.0, t - self._t_last)
        self._t_last = t
        self._take_command(t)
        for frame in self._pending_frames:
            if self._search is not None:
                self._search.observe(frame, t)
        self._pending_frames.clear()
        self._behave(t, dt)
        target_p, target_q = self.mapping.to_device(self.intent_position, self.intent_orientation)
        drift = self.drift.step(dt)
        push = self._rendered.copy()
        push[:3] += self.tremor.force(t - self._t0)
        self.hand.step(target_p + drift, target_q, push, dt)
        position, orientation = self.mapping.to_robot(self.hand.position, self.hand.orientation)
        return DeviceReading(_tuple(position), _tuple(orientation), engaged=self._aligned)  # type: ignore[arg-type]

    def close(self) -> None:
        return None

    # -- behaviour --------------------------------------------------------------------------
    def _enter(self, state: State) -> None:
        self._state = state
        if state not in ON_SKIN:
            self._press = None
            self._search = None
        if state == "idle":
            self._moves = []

    def _take_command(self, t: float) -> None:
        if self._pending is None:
            return
        command, name = self._pending
        self._pending = None
        if command == "stop":
            self._enter("idle")
        elif command == "retract":
            self._plan_retract(t)
        elif name is not None:
            self._plan_approach(t, self.belief[name])

    def _move_to(self, t0: float, position: np.ndarray, orientation: np.ndarray) -> MinimumJerkMove:
        p = self.profile
        start_p, start_q = (
            (self._moves[-1].p1, self._moves[-1].q1)
            if self._moves
            else (self.intent_position, self.intent_orientation)
        )
        probe = MinimumJerkMove(start_p, start_q, position, orientation, t0, 1.0)
        duration = move_duration(
            float(np.linalg.norm(position - start_p)),
            probe.angle_rad,
            p.reach_speed_m_s,
            p.reach_angular_speed_rad_s,
        )
        move = MinimumJerkMove(start_p, start_q, position, orientation, t0, duration)
        self._moves.append(move)
        return move

    def _lift_off(self, t: float, distance_m: float) -> float:
        """A move straight out along the probe's axis to `distance_m` above the believed
        skin (the intent is deeper than the skin while pressing); returns when it ends."""
        if self._press is not None:
            distance_m += max(0.0, self._press.depth_m)
        axis = np.array(so3.z_axis(self.intent_orientation))
        move = self._move_to(t, self.intent_position - distance_m * axis, self.intent_orientation)
        return move.t0_s + move.duration_s

    def _plan_approach(self, t: float, point: BelievedPoint) -> None:
        self._moves = []
        start = t
        if self._state in ON_SKIN:
            start = self._lift_off(t, self.profile.standoff_m)
        standoff = point.position - self.profile.standoff_m * point.inward_normal
        self._move_to(start, standoff, point.orientation)
        self._point = point
        self._enter("approach")

    def _plan_retract(self, t: float) -> None:
        self._moves = []
        self._lift_off(t, self.profile.retract_distance_m)
        self._enter("retract")

    def _behave(self, t: float, dt: float) -> None:
        if self._state in ("approach", "retract"):
            self._follow_moves(t)
        elif self._state in ON_SKIN:
            self._on_skin(t, dt)

    def _follow_moves(self, t: float) -> None:
        while self._moves and self._moves[0].finished(t) and len(self._moves) > 1:
            self._moves.pop(0)
        move = self._moves[0]
        self.intent_position, self.intent_orientation = move.pose(t)
        if not move.finished(t):
            return
        if self._state == "retract":
            self._enter("idle")
        else:
            self._moves = []
            self._press = PressToForce(self.profile, -self.profile.standoff_m)
            self._enter("descend")

    def _on_skin(self, t: float, dt: float) -> None:
        point = self._point
        assert point is not None and self._press is not None
        depth = self._press.step(self.contact_force_n, t, dt)
        if self._state == "descend" and self._press.settled:
            self._search = ImageSearch(self.profile, self._tilt_sign)
            self._state = "hold"
        offset, angle, turn = 0.0, 0.0, 0.0
        if self._search is not None:
            offset, angle, turn = self._search.step(t, dt)
            self._tilt_sign = self._search.tilt_sign
            self._state = "hold" if self._search.mode == "hold" else "search"
        # turned about the probe's own z, slid along its (turned) y, rocked about that y
        turned = so3.compose(point.orientation, so3.exp((0.0, 0.0, turn)))
        across = np.array(so3.rotate(turned, (0.0, 1.0, 0.0)))
        self.intent_position = point.position + offset * across + depth * point.inward_normal
        rock = so3.exp((0.0, angle, 0.0))
        self.intent_orientation = so3.unit(so3.compose(turned, rock))
