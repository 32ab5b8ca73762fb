"""Every schema round-trips; every kind of bad payload gets its own specific error."""

from __future__ import annotations

import json
import math

import numpy as np
import ormsgpack
import pytest
from pydantic import BaseModel

import schemas as s
from schemas.codec import to_dict
from schemas.examples import examples
from schemas.json_schemas import export_all, json_schema


def _pack(fields: dict) -> bytes:
    return ormsgpack.packb(fields)


def _equal(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray):
        return (
            isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and np.array_equal(a, b, equal_nan=True)
        )
    if isinstance(a, BaseModel):
        return type(a) is type(b) and all(_equal(a.__dict__[k], b.__dict__[k]) for k in a.__dict__)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    return a == b


def test_every_registered_schema_has_an_example() -> None:
    # (test modules register schemas of their own, named pleura.test.*: not the wire's)
    wire = {name for name in s.registry() if not name.startswith("pleura.test.")}
    assert set(examples()) == wire


@pytest.mark.parametrize("name", sorted(examples()))
def test_round_trip(name: str) -> None:
    message = examples()[name]
    payload = s.encode(message)
    assert s.peek_schema(payload) == (message.SCHEMA, message.VERSION)
    decoded = s.decode(payload, type(message))
    assert _equal(message, decoded)
    assert s.encode(decoded) == payload  # stable bytes: replays compare payloads byte for byte


def test_small_vectors_are_plain_float_arrays_and_bulk_arrays_raw_bytes() -> None:
    raw = ormsgpack.unpackb(s.encode(examples()["pleura.UltrasoundFrame"]))
    assert raw["probe_position"] == [0.5, -0.1, 0.4]
    assert raw["image"]["dtype"] == "|u1" and raw["image"]["shape"] == [3, 4]
    assert isinstance(raw["image"]["data"], bytes) and len(raw["image"]["data"]) == 12
    assert raw["_schema"] == "pleura.UltrasoundFrame" and raw["_v"] == s.UltrasoundFrame.VERSION


def _cmd_fields() -> dict:
    return to_dict(examples()["pleura.LeaderCommand"])


def test_not_msgpack_is_malformed() -> None:
    with pytest.raises(s.MalformedPayload):
        s.decode(b"\xc1\xc1 definitely not msgpack")
    with pytest.raises(s.MalformedPayload, match="not a map"):
        s.decode(_pack([1, 2, 3]))


def test_unknown_schema() -> None:
    fields = _cmd_fields()
    fields["_schema"] = "pleura.NoSuchThing"
    with pytest.raises(s.UnknownSchema, match="NoSuchThing"):
        s.decode(_pack(fields))
    del fields["_schema"]
    with pytest.raises(s.UnknownSchema):
        s.decode(_pack(fields))
    fields["_schema"] = [1, 2]  # unhashable
    with pytest.raises(s.UnknownSchema):
        s.decode(_pack(fields))


def test_newer_major_version_is_refused_newer_minor_accepted() -> None:
    fields = _cmd_fields()
    fields["_v"] = "2.0"
    with pytest.raises(s.NewerMajorVersion, match=r"2\.0"):
        s.decode(_pack(fields))
    fields["_v"] = "1.7"
    fields["a_field_from_the_future"] = [1, 2, 3]
    decoded = s.decode(_pack(fields), s.LeaderCommand)
    assert decoded.position == (0.5, -0.1, 0.4)


def test_missing_field() -> None:
    fields = _cmd_fields()
    del fields["position"]
    with pytest.raises(s.MissingField) as info:
        s.decode(_pack(fields))
    assert info.value.field == "position"


def test_wrong_type() -> None:
    fields = _cmd_fields()
    fields["engaged"] = "very much so"
    with pytest.raises(s.WrongType) as info:
        s.decode(_pack(fields))
    assert info.value.field == "engaged"
    fields = _cmd_fields()
    fields["position"] = "here"
    with pytest.raises((s.WrongType, s.WrongShape)):
        s.decode(_pack(fields))


@pytest.mark.parametrize("vector", [[1.0, 2.0], [1.0, 2.0, 3.0, 4.0]])
def test_wrong_vector_length(vector: list[float]) -> None:
    fields = _cmd_fields()
    fields["position"] = vector
    with pytest.raises(s.WrongShape):
        s.decode(_pack(fields))


def test_wrong_bulk_array_shape() -> None:
    fields = to_dict(examples()["pleura.UltrasoundFrame"])
    fields["image"]["shape"] = [3, 4, 1]
    with pytest.raises(s.WrongShape, match="shape"):
        s.decode(_pack(fields))
    fields["image"]["shape"] = [5, 4]  # more elements than bytes
    with pytest.raises(s.WrongShape, match="bytes"):
        s.decode(_pack(fields))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_pose(bad: float) -> None:
    fields = _cmd_fields()
    fields["orientation"] = [1.0, 0.0, bad, 0.0]
    with pytest.raises(s.NonFinite):
        s.decode(_pack(fields))
    mesh = to_dict(examples()["pleura.AnatomyModel"])
    vertices = np.frombuffer(mesh["skin_vertices"]["data"], np.float32).copy()
    vertices[4] = bad
    mesh["skin_vertices"]["data"] = vertices.tobytes()
    with pytest.raises(s.NonFinite):
        s.decode(_pack(mesh))


def test_out_of_range_and_unexpected_schema() -> None:
    fields = _cmd_fields()
    fields["seq"] = -1
    with pytest.raises(s.OutOfRange):
        s.decode(_pack(fields))
    with pytest.raises(s.UnexpectedSchema):
        s.decode(s.encode(examples()["pleura.LeaderCommand"]), s.FollowerState)


def test_errors_have_stable_reason_codes() -> None:
    reasons = {
        cls.reason
        for cls in (
            s.MalformedPayload,
            s.UnknownSchema,
            s.NewerMajorVersion,
            s.UnexpectedSchema,
            s.MissingField,
            s.WrongType,
            s.WrongShape,
            s.NonFinite,
            s.OutOfRange,
        )
    }
    assert len(reasons) == 9


def test_json_schemas_export(tmp_path) -> None:
    written = export_all(tmp_path)
    assert len(written) == len(s.registry())
    for path in written:
        schema = json.loads(path.read_text())
        assert schema["title"] == path.name.removesuffix(".schema.json")
        assert "_schema" in schema["properties"]
    anatomy = json_schema(s.AnatomyModel)
    assert "skin_vertices" in anatomy["required"]


def test_encoding_string_names_the_schema() -> None:
    enc = s.encoding_for(s.FollowerState)
    assert enc == "application/msgpack;pleura.FollowerState/1.0"
    assert s.parse_encoding(enc) == ("pleura.FollowerState", "1.0")
    assert s.parse_encoding("application/json") is None
