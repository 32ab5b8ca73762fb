"""The fast decoding path never accepts what pydantic refuses, and decodes the same values
into a read-only twin of the model."""

from __future__ import annotations

import math
from typing import Annotated, ClassVar

import ormsgpack
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import ConfigDict, Field, ValidationError, field_validator

import schemas as s
from schemas.codec import to_dict
from schemas.examples import examples
from schemas.fast_decoder import FAST_REFUSED, TAG_ATTRIBUTES, decode_received, fast_decoder

FLAT = [m for m in examples().values() if fast_decoder(type(m)) is not None]

odd_values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**64 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8),
    st.lists(st.integers(min_value=-5, max_value=5), max_size=8),
    st.sampled_from(["engaged", "hold", "excellent", "nope"]),
    st.dictionaries(st.text(max_size=3), st.integers(min_value=-9, max_value=9), max_size=2),
)


def test_the_hot_messages_have_a_fast_path() -> None:
    hot = (s.LeaderCommand, s.FollowerState, s.VFStatus, s.ClockTick, s.ClockAck, s.EStop)
    for cls in (*hot, s.ExamEvent):
        assert fast_decoder(cls) is not None
    for cls in (s.AnatomyModel, s.UltrasoundFrame):
        assert fast_decoder(cls) is None  # bulk arrays stay with pydantic


def _fields(twin, cls) -> dict:
    return {name: getattr(twin, name) for name in cls.model_fields}


def _decode_fast(cls, payload):
    """The twin msgspec decodes, or None where it refuses (pydantic's to decide)."""
    try:
        return fast_decoder(cls).decode_fast(payload)
    except FAST_REFUSED:
        return None


@pytest.mark.parametrize("message", FLAT, ids=lambda m: m.SCHEMA)
def test_fast_path_accepts_the_valid_example(message: s.Message) -> None:
    cls = type(message)
    payload = s.encode(message)
    twin = _decode_fast(cls, payload)
    assert twin is not None
    assert twin.to_model() == cls.model_validate(ormsgpack.unpackb(payload)) == message
    assert _fields(twin, cls) == dict(message)
    assert (twin.SCHEMA, twin.VERSION, twin.SIM_TIMED) == (cls.SCHEMA, cls.VERSION, cls.SIM_TIMED)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    index=st.integers(min_value=0, max_value=len(FLAT) - 1),
    changes=st.lists(st.tuples(st.integers(min_value=0, max_value=40), odd_values), max_size=4),
    drop=st.integers(min_value=-1, max_value=40),
)
def test_fast_and_pydantic_paths_agree(index: int, changes, drop: int) -> None:
    message = FLAT[index]
    cls = type(message)
    fields = to_dict(message)
    names = [k for k in fields if not k.startswith("_")]
    for position, value in changes:
        fields[names[position % len(names)]] = value
    if drop >= 0:
        fields.pop(names[drop % len(names)], None)
    payload = ormsgpack.packb(fields)
    fast = _decode_fast(cls, payload)
    plain = {k: v for k, v in fields.items() if not k.startswith("_")}
    try:
        slow = cls.model_validate(plain)
    except ValidationError:
        assert fast is None, f"fast path accepted what pydantic refuses: {fields}"
        with pytest.raises(s.PayloadError):
            s.decode(payload, cls)
        with pytest.raises(s.PayloadError):
            fast_decoder(cls).decode(payload)  # what a site's subscription decodes
        return
    received = fast_decoder(cls).decode(payload)  # msgspec's twin, or built from pydantic's
    for twin in (fast, received) if fast is not None else (received,):
        for key, value in slow.__dict__.items():
            got = getattr(twin, key)
            assert type(got) is type(value), key
            if isinstance(value, float) and math.isnan(value):
                continue
            assert got == value, key
    assert s.decode(payload, cls) == slow


def test_non_finite_values_take_the_slow_path_and_get_their_error() -> None:
    fields = to_dict(examples()["pleura.FollowerState"])
    fields["tcp_position"] = [0.0, math.inf, 0.0]
    payload = ormsgpack.packb(fields)
    assert _decode_fast(s.FollowerState, payload) is None
    for decode in (s.decode, decode_received):
        with pytest.raises(s.NonFinite):
            decode(payload, s.FollowerState)


@pytest.mark.parametrize(
    ("field", "value", "error"),
    [
        ("_schema", "pleura.VFStatus", s.UnexpectedSchema),
        ("_schema", "pleura.NoSuchThing", s.UnknownSchema),
        ("_v", "2.0", s.NewerMajorVersion),
    ],
)
def test_a_foreign_schema_tag_takes_the_slow_path_and_gets_its_error(field, value, error) -> None:
    fields = to_dict(examples()["pleura.FollowerState"])
    fields[field] = value
    payload = ormsgpack.packb(fields)
    assert _decode_fast(s.FollowerState, payload) is None
    for decode in (s.decode, decode_received):
        with pytest.raises(error):
            decode(payload, s.FollowerState)


def test_an_older_minor_version_is_pydantics_and_arrives_as_the_same_twin() -> None:
    fields = to_dict(examples()["pleura.ExamEvent"])
    fields["_v"] = "1.0"
    payload = ormsgpack.packb(fields)
    assert _decode_fast(s.ExamEvent, payload) is None
    twin = decode_received(payload, s.ExamEvent)
    assert type(twin) is fast_decoder(s.ExamEvent).twin
    assert twin.to_model() == s.decode(payload, s.ExamEvent)


def test_left_out_defaults_are_filled_in_model_order_with_fresh_factory_values() -> None:
    sent = {"epoch": 1, "seq": 2, "send_time_ns": 3, "_schema": s.VFStatus.SCHEMA}
    sent["_v"] = s.VFStatus.VERSION
    fast = fast_decoder(s.VFStatus)
    first, second = (fast.decode_fast(ormsgpack.packb(sent)) for _ in range(2))
    assert first.to_model() == s.VFStatus(epoch=1, seq=2, send_time_ns=3)
    assert list(fast.twin.__struct_fields__) == [*s.VFStatus.model_fields, *TAG_ATTRIBUTES]
    assert first.active_ribs == [] and first.active_ribs is not second.active_ribs


def test_a_twin_is_read_only_and_its_model_re_encodes_to_the_same_bytes() -> None:
    message = examples()["pleura.FollowerState"]
    payload = s.encode(message)
    fields = ormsgpack.unpackb(payload)
    tags = {"_schema": fields.pop("_schema"), "_v": fields.pop("_v")}
    reordered = ormsgpack.packb(dict(reversed(list(fields.items()))) | tags)
    twins = [fast_decoder(s.FollowerState).decode_fast(p) for p in (payload, reordered)]
    assert twins[0] == twins[1]
    assert s.encode(twins[0].to_model()) == payload
    with pytest.raises(AttributeError):
        twins[0].seq = 7  # type: ignore[misc]


class _Validated(s.StreamMessage):
    """A flat message with a validator of its own: only pydantic can run it."""

    SCHEMA: ClassVar[str] = "pleura.test.Validated"
    VERSION: ClassVar[str] = "1.0"
    value: float = 0.0

    @field_validator("value")
    @classmethod
    def _small(cls, v: float) -> float:
        if abs(v) > 1.0:
            raise ValueError("too large")
        return v


class _Constrained(s.StreamMessage):
    """A flat message with a constraint a twin does not translate (a list's length)."""

    SCHEMA: ClassVar[str] = "pleura.test.Constrained"
    VERSION: ClassVar[str] = "1.0"
    values: Annotated[list[float], Field(max_length=3)] = Field(default_factory=list)


class _Forbidding(s.StreamMessage):
    """A flat message that refuses unknown keys (a twin would ignore them)."""

    SCHEMA: ClassVar[str] = "pleura.test.Forbidding"
    VERSION: ClassVar[str] = "1.0"
    model_config = ConfigDict(extra="forbid")
    value: float = 0.0


class _FiniteList(s.StreamMessage):
    """Finiteness asked of a whole list, not of its elements."""

    SCHEMA: ClassVar[str] = "pleura.test.FiniteList"
    VERSION: ClassVar[str] = "1.0"
    values: Annotated[list[float], Field(allow_inf_nan=False)] = Field(default_factory=list)


BREAKS = {
    _Validated: {"value": 5.0},
    _Constrained: {"values": [1.0, 2.0, 3.0, 4.0]},
    _Forbidding: {"unknown": 1},
}


@pytest.mark.parametrize("model", [_Validated, _Constrained, _Forbidding, _FiniteList])
def test_a_model_with_checks_a_twin_cannot_make_keeps_the_pydantic_path(model) -> None:
    assert fast_decoder(model) is None
    if model not in BREAKS:
        return
    too_much = BREAKS[model]
    payload = s.encode(model(epoch=1, seq=1, send_time_ns=1))
    fields = ormsgpack.unpackb(payload)
    fields.update(too_much)
    with pytest.raises(s.PayloadError):
        decode_received(ormsgpack.packb(fields), model)
