"""New sender epochs for each further pass of a looped replay.

Receivers drop a sequence number that goes backwards within one sender epoch (reordering);
a loop restarts every stream's sequence, so each pass after the first gets fresh epochs.
The mapping is a deterministic function of (replay salt, pass, original epoch), so a
stream and the echoes of it in other streams (`echo_epoch`) stay consistent within a pass.
Only those two fields change; every other byte of the map is packed back as it was.
"""

from __future__ import annotations

import hashlib

import ormsgpack

EPOCH_FIELDS = ("epoch", "echo_epoch")


class EpochRewriter:
    def __init__(self, salt: int) -> None:
        self.salt = salt
        self._cache: dict[tuple[int, int], int] = {}
        self.rewritten = 0

    def epoch_for(self, pass_index: int, epoch: int) -> int:
        """The epoch standing in for `epoch` on pass `pass_index` (pass 0: unchanged)."""
        if pass_index == 0:
            return epoch
        found = self._cache.get((pass_index, epoch))
        if found is None:
            digest = hashlib.blake2b(
                f"{self.salt}:{pass_index}:{epoch}".encode(), digest_size=8
            ).digest()
            found = int.from_bytes(digest, "little") >> 1  # 63 bits, like live epochs
            self._cache[(pass_index, epoch)] = found
        return found

    def rewrite(self, pass_index: int, payload: bytes) -> bytes:
        """The payload for pass `pass_index`: identical bytes on pass 0."""
        if pass_index == 0:
            return payload
        try:
            fields = ormsgpack.unpackb(payload)
        except Exception:  # not msgpack: nothing to rewrite
            return payload
        if not isinstance(fields, dict) or "epoch" not in fields:
            return payload
        for name in EPOCH_FIELDS:
            value = fields.get(name)
            if not isinstance(value, int) or isinstance(value, bool):
                continue
            if name == "epoch" or value:  # echo_epoch 0 means "nothing echoed yet"
                fields[name] = self.epoch_for(pass_index, value)
        self.rewritten += 1
        return ormsgpack.packb(fields)
