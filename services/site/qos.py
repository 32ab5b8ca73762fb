"""QoS per kind of stream: control streams real-time and express, bulk data lower priority.

Commands and state use DROP congestion control: a stale sample is worth less than no sample,
and a blocked publisher would stall the 1 kHz loop.
"""

from __future__ import annotations

from enum import Enum

import zenoh


class StreamKind(Enum):
    CONTROL = "control"  # leader/cmd, follower/state, follower/vf, clock
    EVENT = "event"  # exam events, e-stop, settings: must arrive
    BULK = "bulk"  # ultrasound, camera frames, anatomy model
    TELEMETRY = "telemetry"  # link statistics


def publisher_qos(kind: StreamKind) -> dict[str, object]:
    if kind is StreamKind.CONTROL:
        return {
            "priority": zenoh.Priority.REAL_TIME,
            "congestion_control": zenoh.CongestionControl.DROP,
            "express": True,
            "reliability": zenoh.Reliability.RELIABLE,
        }
    if kind is StreamKind.EVENT:
        return {
            "priority": zenoh.Priority.INTERACTIVE_HIGH,
            "congestion_control": zenoh.CongestionControl.BLOCK,
            "express": True,
            "reliability": zenoh.Reliability.RELIABLE,
        }
    if kind is StreamKind.BULK:
        return {
            "priority": zenoh.Priority.DATA_LOW,
            "congestion_control": zenoh.CongestionControl.DROP,
            "express": False,
            "reliability": zenoh.Reliability.RELIABLE,
        }
    return {
        "priority": zenoh.Priority.BACKGROUND,
        "congestion_control": zenoh.CongestionControl.DROP,
        "express": False,
        "reliability": zenoh.Reliability.RELIABLE,
    }


_CONTROL = ("leader/cmd", "follower/state", "follower/vf", "clock/")
_EVENT = ("exam/events", "estop", "settings/", "follower/vf_switch")
_BULK = ("follower/us", "follower/camera/", "anatomy/")


def stream_kind(key: str) -> StreamKind:
    """The StreamKind of a session key (telemetry when unknown): one table for the live
    sites' publishers and for a replay, which only knows the recorded key."""
    parts = key.split("/", 2)
    rest = parts[2] if len(parts) == 3 and parts[0] == "pleura" else key
    if rest.startswith("net/") and rest.endswith("/settings"):
        return StreamKind.EVENT
    for prefixes, kind in (
        (_CONTROL, StreamKind.CONTROL),
        (_EVENT, StreamKind.EVENT),
        (_BULK, StreamKind.BULK),
    ):
        if any(rest == p or (p.endswith("/") and rest.startswith(p)) for p in prefixes):
            return kind
    return StreamKind.TELEMETRY


def qos_for_key(key: str) -> dict[str, object]:
    return publisher_qos(stream_kind(key))
