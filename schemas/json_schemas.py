"""JSON Schemas of every message, used as MCAP channel schemas."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from schemas.base import Message, registry
from schemas.codec import SCHEMA_FIELD, VERSION_FIELD


def json_schema(cls: type[Message]) -> dict[str, Any]:
    schema = cls.model_json_schema()
    schema["$id"] = f"{cls.SCHEMA}/{cls.VERSION}"
    schema["title"] = cls.SCHEMA
    props = schema.setdefault("properties", {})
    props[SCHEMA_FIELD] = {"type": "string", "const": cls.SCHEMA}
    props[VERSION_FIELD] = {"type": "string", "description": f"major.minor, now {cls.VERSION}"}
    return schema


def json_schema_bytes(cls: type[Message]) -> bytes:
    return json.dumps(json_schema(cls), sort_keys=True).encode()


def export_all(directory: Path) -> list[Path]:
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, cls in sorted(registry().items()):
        path = directory / f"{name}.schema.json"
        path.write_text(json.dumps(json_schema(cls), indent=2, sort_keys=True) + "\n")
        written.append(path)
    return written
