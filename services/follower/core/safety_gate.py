"""The follower's safety layer: from raw leader commands to the one safe reference.

Fed every cycle with what arrived (receive time on the follower's clock, the decoded
LeaderCommand), the e-stop state and the measured TCP pose; returns the safe reference,
the mode and the transitions (each one an exam event, kind `safety.<mode>`). Pure logic:
no clock, no I/O.

Modes (schemas.follower_state.FollowerMode):
- idle: not commanded; holds the last safe reference (impedance keeps the probe compliant).
- engaged: follows the command, rate-limited. Entered only when the command says
  `engaged`, is fresh and the link grades `engage_min_quality` (good) or better; left for
  hold when commands go stale (> `command_timeout_s`, 20 ms) or the link drops to poor.
- hold: holds the last safe reference; resumes through the same checks as engaging (so
  after a stale period it resumes once the gap has left the link-quality window, 0.2 s).
- retract: after `outage_timeout_s` without commands, backs the probe off
  `retract_distance_m` along −z of the tool (away from the skin) and stays there,
  compliant; resumes through the same checks.
- estop: the reference freezes at the measured pose at once (the impedance brakes the
  arm); released to idle, never straight back to engaged.
- fault: entered by the caller (e.g. a controller-input rejection it cannot recover from);
  holds until `clear_fault`.

Per command: a new sender epoch (restarted leader, looped replay) resets sequence tracking
and the link grade, and an engaged follower holds until the new stream earns its grade;
within an epoch a repeated or older seq is dropped; non-finite values, quaternions far from
unit norm and jumps beyond the hard bound are rejected with a counted reason (and do not
count as fresh); positions outside the workspace box are clamped.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from schemas.follower_state import FollowerMode, LinkQuality
from services.follower.core.connection_quality import (
    ConnectionQualityConfig,
    ConnectionQualityMonitor,
    at_least,
)
from services.follower.core.reference_validation import (
    ReferenceLimits,
    Vector3,
    bound_step,
    validate_reference,
)
from services.geometry.so3 import Quat, normalise, z_axis


@dataclass(frozen=True)
class SafetyConfig:
    command_timeout_s: float = 0.020
    outage_timeout_s: float = 0.25
    """No command for this long is an outage (killed leader, cut link): retract."""
    retract_distance_m: float = 0.005
    retract_speed_m_s: float = 0.01
    engage_min_quality: LinkQuality = "good"
    stay_min_quality: LinkQuality = "fair"
    """Hysteresis: engaging needs good, staying engaged needs fair."""
    reference: ReferenceLimits = field(default_factory=ReferenceLimits)
    link: ConnectionQualityConfig = field(default_factory=ConnectionQualityConfig)


@dataclass(frozen=True)
class Transition:
    time_ns: int
    previous: FollowerMode
    mode: FollowerMode
    reason: str

    @property
    def event_kind(self) -> str:
        """ExamEvent kind: `safety.<mode>` (`safety.new_epoch` when the mode stays)."""
        return f"safety.{self.mode}" if self.mode != self.previous else f"safety.{self.reason}"


class GateOutput(NamedTuple):
    mode: FollowerMode
    position: Vector3
    orientation: Quat
    link_quality: LinkQuality
    transitions: list[Transition]
    dropped: list[str]
    """Reasons of the commands dropped since the previous step."""


class AcceptedCommand(NamedTuple):
    """A leader command as the gate accepted it (orientation normalised)."""

    position: Vector3
    orientation: Quat
    engaged: bool
    receive_ns: int
    epoch: int
    seq: int
    send_time_ns: int


class SafetyGate:
    def __init__(
        self,
        position: Sequence[float],
        orientation: Sequence[float],
        config: SafetyConfig | None = None,
        follower_epoch: int | None = None,
    ) -> None:
        """`follower_epoch`: this follower's own sender epoch; echoes of another epoch (a
        state of a previous follower process) give no RTT sample."""
        self.config = config or SafetyConfig()
        self.follower_epoch = follower_epoch
        self.monitor = ConnectionQualityMonitor(self.config.link)
        self.mode: FollowerMode = "idle"
        self.position: Vector3 = tuple(float(v) for v in position)  # type: ignore[assignment]
        self.orientation: Quat = normalise(orientation)
        self.rejections: Counter[str] = Counter()
        self.clamped = 0
        self._latest: AcceptedCommand | None = None
        self._epoch: int | None = None
        self._last_seq: int | None = None
        self._epoch_changed = False
        self._dropped: list[str] = []
        self._retract_target: Vector3 | None = None
        self._timeout_ns = round(self.config.command_timeout_s * 1e9)
        self._outage_ns = round(self.config.outage_timeout_s * 1e9)

    @property
    def latest(self) -> AcceptedCommand | None:
        """The last command accepted (None before the first): what the gate tracks."""
        return self._latest

    # arrivals ---------------------------------------------------------------------------
    def receive(self, command: Any, receive_ns: int) -> str | None:
        """Check one decoded command on arrival. Returns the drop reason, or None."""
        epoch, seq = int(command.epoch), int(command.seq)
        if epoch != self._epoch:
            if self._epoch is not None:
                self._epoch_changed = True
            self._epoch, self._last_seq = epoch, None
            self.monitor.reset()
        elif self._last_seq is not None and seq <= self._last_seq:
            return self._drop("repeated" if seq == self._last_seq else "out_of_order")
        self._last_seq = seq
        check = validate_reference(
            command.position,
            command.orientation,
            self.position,
            self.orientation,
            self.config.reference,
            step_limit=False,
        )
        if not check.ok:
            return self._drop(check.reason or "invalid")
        self.clamped += check.clamped
        self._latest = AcceptedCommand(
            check.position,
            check.orientation,
            bool(command.engaged),
            receive_ns,
            epoch,
            seq,
            int(command.send_time_ns),
        )
        echo_send = int(getattr(command, "echo_send_time_ns", 0))
        if self.follower_epoch is not None and getattr(command, "echo_epoch", None) != (
            self.follower_epoch
        ):
            echo_send = 0
        self.monitor.on_command(receive_ns, seq, echo_send, int(getattr(command, "echo_age_ns", 0)))
        return None

    def _drop(self, reason: str) -> str:
        self.rejections[reason] += 1
        self._dropped.append(reason)
        return reason

    # per cycle --------------------------------------------------------------------------
    def step(
        self,
        now_ns: int,
        tcp_position: Sequence[float],
        tcp_orientation: Sequence[float],
        estop: bool = False,
        command: Any | None = None,
        receive_ns: int | None = None,
    ) -> GateOutput:
        """One cycle. `command` (optional) is received first, at `receive_ns` or now."""
        if command is not None:
            self.receive(command, now_ns if receive_ns is None else receive_ns)
        transitions: list[Transition] = []
        quality = self.monitor.quality(now_ns)

        def go(mode: FollowerMode, reason: str) -> None:
            transitions.append(Transition(now_ns, self.mode, mode, reason))
            self.mode = mode

        if estop and self.mode != "estop":
            go("estop", "estop")
            self.position = tuple(float(v) for v in tcp_position)  # type: ignore[assignment]
            self.orientation = normalise(tcp_orientation)
        elif self.mode == "estop":
            if not estop:
                go("idle", "estop_released")
        elif self.mode != "fault":
            self._advance(now_ns, quality, go)
        dropped, self._dropped = self._dropped, []
        return GateOutput(self.mode, self.position, self.orientation, quality, transitions, dropped)

    def _advance(self, now_ns: int, quality: LinkQuality, go: Any) -> None:
        latest = self._latest
        age = math.inf if latest is None else now_ns - latest.receive_ns
        fresh = age <= self._timeout_ns
        if self._epoch_changed:
            self._epoch_changed = False
            if self.mode == "engaged":
                go("hold", "new_epoch")
            else:
                go(self.mode, "new_epoch")
        can_engage = (
            fresh
            and latest is not None
            and latest.engaged
            and at_least(quality, self.config.engage_min_quality)
        )
        if self.mode == "engaged":
            if not fresh:
                go("hold", "stale")
            elif not latest.engaged:  # type: ignore[union-attr]
                go("idle", "disengaged")
            elif not at_least(quality, self.config.stay_min_quality):
                go("hold", f"link_{quality}")
        elif self.mode == "hold":
            if age > self._outage_ns:
                go("retract", "outage")
                self._retract_target = self._retract_point()
            elif can_engage:
                go("engaged", "resumed")
        elif self.mode == "retract":
            if can_engage:
                go("engaged", "resumed")
        elif self.mode == "idle" and can_engage:
            go("engaged", "engage")

        if self.mode == "engaged" and latest is not None:
            self._track(latest.position, latest.orientation)
        elif self.mode == "retract" and self._retract_target is not None:
            self._move_toward(self._retract_target, self.config.retract_speed_m_s * 1e-3)

    def _track(self, position: Vector3, orientation: Quat) -> None:
        # finite, unit and clamped since `receive`: only the jump bound and the step remain
        check = bound_step(
            position, orientation, self.position, self.orientation, self.config.reference
        )
        if check.ok:
            self.position, self.orientation = check.position, check.orientation
        else:
            self.rejections[check.reason or "invalid"] += 1

    def _retract_point(self) -> Vector3:
        zx, zy, zz = z_axis(self.orientation)
        d = self.config.retract_distance_m
        x, y, z = self.position
        return (x - d * zx, y - d * zy, z - d * zz)

    def _move_toward(self, target: Vector3, max_step: float) -> None:
        dx, dy, dz = (t - p for t, p in zip(target, self.position, strict=True))
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        k = 1.0 if dist <= max_step else max_step / dist
        x, y, z = self.position
        self.position = (x + k * dx, y + k * dy, z + k * dz)

    # external events --------------------------------------------------------------------
    def fault(self, now_ns: int, reason: str) -> Transition:
        transition = Transition(now_ns, self.mode, "fault", reason)
        self.mode = "fault"
        return transition

    def clear_fault(self, now_ns: int) -> Transition | None:
        if self.mode != "fault":
            return None
        transition = Transition(now_ns, "fault", "idle", "fault_cleared")
        self.mode = "idle"
        return transition

    def echo(self, now_ns: int) -> dict[str, int]:
        """FollowerState echo fields of the last accepted command (RTT without clock sync)."""
        latest = self._latest
        if latest is None:
            return {"echo_epoch": 0, "echo_seq": 0, "echo_send_time_ns": 0, "echo_age_ns": 0}
        return {
            "echo_epoch": latest.epoch,
            "echo_seq": latest.seq,
            "echo_send_time_ns": latest.send_time_ns,
            "echo_age_ns": max(0, now_ns - latest.receive_ns),
        }
