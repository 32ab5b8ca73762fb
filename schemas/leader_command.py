"""The leader's 1 kHz command: the operator's reference pose for the probe."""

from __future__ import annotations

from typing import ClassVar

from pydantic import Field

from schemas.base import FiniteFloat, Quat, StreamMessage, Vec3


class LeaderCommand(StreamMessage):
    """Reference TCP pose in the robot base frame, clutch state and buttons.

    `echo_*` repeat the last FollowerState the leader received (epoch, seq, send time) and
    how long it had been held before this send, so the follower measures RTT without clock
    sync. `sim_time_ns` is set on the lockstep clock only.
    """

    SCHEMA: ClassVar[str] = "pleura.LeaderCommand"
    VERSION: ClassVar[str] = "1.0"
    SIM_TIMED: ClassVar[bool] = True

    position: Vec3
    orientation: Quat
    engaged: bool = False
    buttons: int = Field(default=0, ge=0)
    echo_epoch: int = 0
    echo_seq: int = 0
    echo_send_time_ns: int = 0
    echo_age_ns: int = 0
    sim_time_ns: int | None = None
    gripper: FiniteFloat = 0.0
