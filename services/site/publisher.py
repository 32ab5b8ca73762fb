"""A publisher of one schema on one key, and its two send paths.

- Models: `publish(message)` or `publish(**fields)` validates, stamps (sender epoch,
  sequence number, monotonic send time), encodes and sends, and returns the message as sent.
  For everything that is not a 1 kHz stream: events, settings, frames, models.
- Wire maps: `fields()` gives a map of the schema to fill in, `send_fields(map)` stamps,
  packs and sends it without building the model; receivers validate it. For the 1 kHz
  streams; the path is fast_path.MapSender (why it is written as it is: there).

Both go out through the site's injected network model, and on the lockstep clock a 1 kHz
stream's payloads wait for the next hand-off (hand_off_batch).
"""

from __future__ import annotations

import os
import time
from typing import Any, Generic, TypeVar

import zenoh

from schemas import Message, StreamMessage, encoding_for
from schemas.codec import pack_fields, pack_plain_fields
from schemas.wire_map import REQUIRED, blank_map
from services.site.fast_path import MapSender
from services.site.hand_off_batch import HandOffBatch
from services.site.qos import StreamKind, publisher_qos
from services.site.site_edge import SiteEdge

VALIDATE_SEND = os.environ.get("PLEURA_VALIDATE_SEND", "") not in ("", "0")
"""Validate wire maps on the sending side too (`make test` sets PLEURA_VALIDATE_SEND=1)."""

M = TypeVar("M", bound=Message)


class Publisher(MapSender, Generic[M]):
    """Publishes one schema on one key with the QoS of its stream kind (`Site.publisher`)."""

    def __init__(self, site: SiteEdge, key: str, cls: type[M], kind: StreamKind) -> None:
        self.site = site
        self.key = key
        self.cls = cls
        self.kind = kind
        self.seq = 0
        """The last sequence number sent (a stream message's; 0 before the first)."""
        self._stream = issubclass(cls, StreamMessage)
        self._bulk = cls.HAS_BULK
        self._validates = VALIDATE_SEND or cls.HAS_BULK
        self._pack = pack_plain_fields
        """How `send_fields` packs: plain values until a caller hands it a numpy value."""
        self._blank, self._factories = blank_map(cls)
        self._schema_name, self._schema_version = cls.SCHEMA, cls.VERSION
        qos = publisher_qos(kind)
        lockstep = site.clock.name == "lockstep"
        if lockstep:
            # Simulated time waits for every sample a site announced: a sample dropped under
            # congestion would stall the run for good, and blocking costs only wall time.
            qos["congestion_control"] = zenoh.CongestionControl.BLOCK
        encoding = zenoh.Encoding(encoding_for(cls))
        self._publisher = site.session.declare_publisher(key, encoding=encoding, **qos)
        self._batch: HandOffBatch | None = None
        """Lockstep, 1 kHz streams: the payloads held for the next hand-off (`flush`)."""
        if lockstep and kind is StreamKind.CONTROL and cls.SIM_TIMED:
            self._batch = HandOffBatch(self._publisher, cls)

    def publish(self, message: M | None = None, /, **fields: Any) -> M:
        """The send path for models: validate `message` (or the model built from `fields`),
        stamp it with this publisher's epoch, seq and send time (a message's own stamps are
        replaced), encode and send it; returns the message as sent. A message the model
        refuses raises pydantic's ValidationError and spends no seq number."""
        if message is not None:
            if fields or type(message) is not self.cls:
                raise TypeError(f"publish takes a {self.cls.__name__} or its fields, not both")
            fields = dict(message)
        return self.send_fields(fields, validate=True)  # type: ignore[no-any-return]

    @property
    def packs_numpy(self) -> bool:
        """Whether `send_fields` packs with numpy support: from the first numpy value a map
        of this stream held on (plain values pack faster without it)."""
        return self._pack is pack_fields

    def _validated(self, fields: dict[str, Any]) -> M:
        """The model of a stamped map (unset fields and the schema tag are the model's to
        fill); a refused map takes its seq number back and raises."""
        try:
            return self.cls(
                **{k: v for k, v in fields.items() if v is not REQUIRED and k[0] != "_"}
            )
        except ValueError:
            self._unstamp()
            raise

    def _put_modelled(self, payload: bytes) -> None:
        """Send a payload that a lockstep batch holds, or the network model may delay or
        drop (first through the model, then known to pass unchanged)."""
        if self._batch is not None:
            self._batch.add(payload)
            return
        publisher = self._publisher
        injector = self.site.injector
        if injector.unmodelled(self.key, "out"):
            publisher.put(payload)
            return
        injector.route(self.key, "out", lambda: publisher.put(payload), time.monotonic_ns())

    def flush(self) -> int:
        """A lockstep hand-off: send the payloads held for it as one sample; returns how
        many (0 for a stream that holds none)."""
        return 0 if self._batch is None else self._batch.flush()

    @property
    def matched(self) -> bool:
        """Whether some subscriber, on this site or another, matches the key now (Zenoh's
        matching status): a sample sent from then on reaches it."""
        return bool(self._publisher.matching_status.matching)

    def undeclare(self) -> None:
        self._publisher.undeclare()
