"""Bulk arrays (meshes, images, point clouds) as raw little-endian bytes plus dtype and shape.

On the wire a bulk array is the msgpack map {"dtype": "<f4", "shape": [N, 3], "data": bin},
as viser does for its websocket messages; in Python it is a read-only numpy array.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import GetCoreSchemaHandler, GetJsonSchemaHandler
from pydantic_core import PydanticCustomError, core_schema


@dataclass(frozen=True)
class BulkSpec:
    """Allowed dtype and shape of a bulk array field; None in `shape` is a free dimension."""

    dtype: str
    shape: tuple[int | None, ...]
    finite: bool = True

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        return core_schema.no_info_plain_validator_function(
            self.validate,
            serialization=core_schema.plain_serializer_function_ser_schema(to_wire),
        )

    def __get_pydantic_json_schema__(
        self, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler
    ) -> dict[str, Any]:
        return {
            "type": "object",
            "description": f"bulk array, dtype {np.dtype(self.dtype).str}, shape "
            f"{[d if d is not None else 'any' for d in self.shape]}, raw little-endian bytes",
            "properties": {
                "dtype": {"type": "string", "const": np.dtype(self.dtype).newbyteorder("<").str},
                "shape": {"type": "array", "items": {"type": "integer", "minimum": 0}},
                "data": {"type": "string", "contentEncoding": "base64"},
            },
            "required": ["dtype", "shape", "data"],
        }

    def validate(self, value: Any) -> np.ndarray:
        array = from_wire(value) if isinstance(value, dict) else value
        if not isinstance(array, np.ndarray):
            raise PydanticCustomError(
                "array_type", "expected a bulk array, got {got}", {"got": type(value).__name__}
            )
        want = np.dtype(self.dtype)
        if array.dtype != want:
            if array.dtype.kind != want.kind and not (
                want.kind == "f" and array.dtype.kind in "iu"
            ):
                raise PydanticCustomError(
                    "array_dtype",
                    "array dtype {got} is not {want}",
                    {"got": str(array.dtype), "want": str(want)},
                )
            array = array.astype(want)
        if len(array.shape) != len(self.shape) or any(
            w is not None and g != w for g, w in zip(array.shape, self.shape, strict=False)
        ):
            raise PydanticCustomError(
                "array_shape",
                "array shape {got} does not match {want}",
                {"got": list(array.shape), "want": ["*" if d is None else d for d in self.shape]},
            )
        if self.finite and want.kind == "f" and not np.isfinite(array).all():
            raise PydanticCustomError("finite_number", "array holds non-finite values", {})
        return array


def to_wire(array: np.ndarray) -> dict[str, Any]:
    little = array.astype(array.dtype.newbyteorder("<"), copy=False)
    return {
        "dtype": little.dtype.str,
        "shape": list(little.shape),
        "data": np.ascontiguousarray(little).tobytes(),
    }


def from_wire(value: dict[str, Any]) -> np.ndarray:
    try:
        dtype = np.dtype(value["dtype"])
        shape = tuple(int(d) for d in value["shape"])
        data = value["data"]
    except (KeyError, TypeError, ValueError) as exc:
        raise PydanticCustomError(
            "array_type", "bulk array needs dtype, shape and data: {err}", {"err": str(exc)}
        ) from None
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise PydanticCustomError("array_type", "bulk array data must be bytes", {})
    expected = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    if len(data) != expected:
        raise PydanticCustomError(
            "array_shape",
            "bulk array holds {got} bytes, shape {shape} of {dtype} needs {want}",
            {"got": len(data), "shape": list(shape), "dtype": dtype.str, "want": expected},
        )
    array = np.frombuffer(data, dtype=dtype).reshape(shape)
    return array
