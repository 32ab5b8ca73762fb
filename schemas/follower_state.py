"""The follower's 1 kHz state: robot, probe, measured wrench, constrained pose, mode."""

from __future__ import annotations

from typing import ClassVar, Literal

from schemas.base import JointVector, Quat, StreamMessage, Vec3, Wrench

FollowerMode = Literal["idle", "engaged", "hold", "retract", "estop", "fault"]
LinkQuality = Literal["excellent", "good", "fair", "poor", "lost"]


class FollowerState(StreamMessage):
    """Robot state after one control cycle, in the robot base frame.

    `echo_*` repeat the last accepted LeaderCommand (epoch, seq, send time) and how long it
    was held before this send: the leader's RTT is now − echo_send_time_ns.
    `wrench` is the measured (or estimated) external wrench at the TCP.
    """

    SCHEMA: ClassVar[str] = "pleura.FollowerState"
    VERSION: ClassVar[str] = "1.0"
    SIM_TIMED: ClassVar[bool] = True

    echo_epoch: int = 0
    echo_seq: int = 0
    echo_send_time_ns: int = 0
    echo_age_ns: int = 0
    q: JointVector
    dq: JointVector
    tau: JointVector
    tcp_position: Vec3
    tcp_orientation: Quat
    wrench: Wrench
    reference_position: Vec3
    reference_orientation: Quat
    constrained_position: Vec3
    constrained_orientation: Quat
    mode: FollowerMode = "idle"
    link_quality: LinkQuality = "lost"
    sim_time_ns: int | None = None
