"""Which kind of stream a recorded key is, so a replay publishes it with the live QoS.

The live sites choose a `StreamKind` per publisher; a recording only keeps the key, so the
replay infers the kind from the key's place in the session's key table.
"""

from __future__ import annotations

from services.site.qos import StreamKind, publisher_qos

_CONTROL = ("leader/cmd", "follower/state", "follower/vf", "clock/")
_EVENT = ("exam/events", "estop", "settings/")
_BULK = ("follower/us", "follower/camera/", "anatomy/")


def stream_kind(key: str) -> StreamKind:
    """The StreamKind a live site uses for `key` (telemetry when unknown)."""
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
