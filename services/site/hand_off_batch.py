"""Lockstep: a 1 kHz stream's payloads held back and sent once per hand-off, as one sample.

On the lockstep clock a site runs a quantum of cycles between two hand-offs, and the other
sites need its outputs only from the hand-off on (see lockstep). One Zenoh `put` per quantum
then does what one per cycle did: the payloads wait here and leave together at the hand-off,
as a batch sample (schemas.batch) that receivers take apart message by message.
"""

from __future__ import annotations

import threading

import zenoh

from schemas import Message
from schemas.batch import batch_encoding, pack_batch


class HandOffBatch:
    """The payloads one publisher holds for the next hand-off (any thread adds)."""

    def __init__(self, publisher: zenoh.Publisher, cls: type[Message]) -> None:
        self._publisher = publisher
        self._encoding = zenoh.Encoding(batch_encoding(cls))
        self._held: list[bytes] = []
        self._lock = threading.Lock()

    def add(self, payload: bytes) -> None:
        with self._lock:
            self._held.append(payload)

    def flush(self) -> int:
        """Send what is held, as one sample (a batch when several); returns how many."""
        if not self._held:
            return 0
        with self._lock:
            held, self._held = self._held, []
        if len(held) == 1:
            self._publisher.put(held[0])
        else:
            self._publisher.put(pack_batch(held), encoding=self._encoding)
        return len(held)
