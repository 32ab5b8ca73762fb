"""Batches: several payloads of one key in one sample, each element a whole message."""

from __future__ import annotations

import ormsgpack
import pytest

import schemas as s
from schemas.batch import (
    batch_encoding,
    element_encoding,
    is_batch,
    pack_batch,
    payloads_in,
    unpack_batch,
)

POSE = {"position": (0.5, 0.0, 0.4), "orientation": (1.0, 0.0, 0.0, 0.0)}


def _command(seq: int) -> bytes:
    return s.encode(s.LeaderCommand(epoch=7, seq=seq, send_time_ns=seq, engaged=True, **POSE))


def test_a_batch_carries_whole_payloads_in_order() -> None:
    payloads = [_command(i) for i in range(1, 6)]
    batch = pack_batch(payloads)
    assert is_batch(batch) and not any(is_batch(p) for p in payloads)
    assert unpack_batch(batch) == payloads
    assert [s.decode(p, s.LeaderCommand).seq for p in payloads_in(batch)] == [1, 2, 3, 4, 5]
    assert payloads_in(payloads[0]) == [payloads[0]]
    # beyond 15 elements msgpack switches to a longer array header: still a batch
    assert is_batch(pack_batch([_command(1)] * 20))


def test_the_batch_encoding_names_its_elements_schema() -> None:
    encoding = batch_encoding(s.FollowerState)
    assert element_encoding(encoding) == s.encoding_for(s.FollowerState)
    assert s.parse_encoding(encoding) is None  # not to be taken for a single message
    assert element_encoding(s.encoding_for(s.FollowerState)) is None


@pytest.mark.parametrize(
    "payload, says",
    [
        (b"\x91\xc1", "not valid msgpack"),
        (ormsgpack.packb([1, 2]), "array of payloads"),
        (ormsgpack.packb([]), "empty"),
    ],
)
def test_a_malformed_batch_is_refused_with_its_reason(payload: bytes, says: str) -> None:
    with pytest.raises(s.MalformedPayload, match=says):
        unpack_batch(payload)
