"""The MCAP side of the recorder: channels per key, JSON Schema per message, chunk policy.

The file is written with unbuffered `os.write` calls, one per finished chunk, and a chunk is
closed when it reaches `chunk_size` bytes or has been open `chunk_interval_s`: a recorder that
is killed outright (SIGKILL, power loss of the process) leaves every closed chunk on disk,
and `recovery.recover` turns that prefix into an indexed file.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer

from schemas import parse_encoding, registry
from schemas.json_schemas import json_schema_bytes
from services import __version__

MESSAGE_ENCODING = "msgpack"
SCHEMA_ENCODING = "jsonschema"
RECORD_OVERHEAD = 31
"""Bytes of a Message record beyond its payload (opcode, length, channel, seq, times)."""


class DirectFile:
    """A write-only file without user-space buffering: what `write` returns is in the kernel.

    The MCAP writer treats any object with write/tell/flush as its stream.
    """

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._offset = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        self._offset += len(data)
        return len(data)

    def tell(self) -> int:
        return self._offset

    def flush(self) -> None:
        return None

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


def compression_type(name: str) -> CompressionType:
    try:
        return {
            "zstd": CompressionType.ZSTD,
            "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE,
        }[name]
    except KeyError:
        raise ValueError(f"compression must be zstd, lz4 or none, not {name!r}") from None


class McapSink:
    """Writes raw samples to MCAP: one channel per (key, Zenoh encoding). Not thread-safe:
    one writer thread owns it."""

    def __init__(
        self,
        path: Path,
        *,
        chunk_size: int = 1 << 20,
        chunk_interval_s: float = 1.0,
        compression: str = "zstd",
    ) -> None:
        self.path = Path(path)
        self._file = DirectFile(self.path)
        # The sink decides when a chunk ends; the writer's own size limit never triggers.
        self._writer = Writer(
            self._file,
            chunk_size=1 << 62,
            compression=compression_type(compression),
        )
        self._writer.start(profile="", library=f"pleura-recorder/{__version__}")
        self._chunk_size = chunk_size
        self._chunk_interval_ns = int(chunk_interval_s * 1e9)
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}
        self._chunk_bytes = 0
        self._chunk_opened_ns: int | None = None
        self.written = 0
        self.chunks = 0
        self.finished = False

    # -- channels -----------------------------------------------------------------------
    def _schema_id(self, encoding: str) -> int:
        parsed = parse_encoding(encoding)
        if parsed is None:
            return 0
        name, version = parsed
        found = self._schemas.get(name)
        if found is not None:
            return found
        cls = registry().get(name)
        if cls is not None:
            data = json_schema_bytes(cls)
        else:  # a schema this build does not know: keep its name, describe it minimally
            data = json.dumps({"title": name, "$id": f"{name}/{version}"}).encode()
        schema_id = self._writer.register_schema(name=name, encoding=SCHEMA_ENCODING, data=data)
        self._schemas[name] = schema_id
        return schema_id

    def channel_id(self, key: str, encoding: str) -> int:
        found = self._channels.get((key, encoding))
        if found is not None:
            return found
        schema_id = self._schema_id(encoding)
        message_encoding = MESSAGE_ENCODING if schema_id else (encoding or "unknown")
        channel_id = self._writer.register_channel(
            topic=key,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata={"zenoh_encoding": encoding},
        )
        self._channels[(key, encoding)] = channel_id
        return channel_id

    # -- data ---------------------------------------------------------------------------
    def write(
        self, key: str, encoding: str, payload: bytes, log_time: int, publish_time: int
    ) -> None:
        channel = self.channel_id(key, encoding)
        self._writer.add_message(
            channel_id=channel,
            log_time=log_time,
            data=payload,
            publish_time=publish_time,
            sequence=0,
        )
        self.written += 1
        self._chunk_bytes += len(payload) + RECORD_OVERHEAD
        if self._chunk_opened_ns is None:
            self._chunk_opened_ns = time.monotonic_ns()
        if self._chunk_bytes >= self._chunk_size:
            self.close_chunk()

    def close_chunk_if_old(self, now_ns: int | None = None) -> None:
        """Close the open chunk once it has been open the chunk interval."""
        if self._chunk_opened_ns is None:
            return
        now = time.monotonic_ns() if now_ns is None else now_ns
        if now - self._chunk_opened_ns >= self._chunk_interval_ns:
            self.close_chunk()

    def close_chunk(self) -> None:
        if self._chunk_opened_ns is None:
            return
        self._writer.flush()
        self.chunks += 1
        self._chunk_bytes = 0
        self._chunk_opened_ns = None

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record, written to disk at once (outside chunks)."""
        self._writer.add_metadata(name, {k: str(v) for k, v in data.items()})

    def finish(self) -> None:
        """Close the last chunk, write the summary and indexes, close the file."""
        if self.finished:
            return
        if self._chunk_opened_ns is not None:
            self.chunks += 1
        self._writer.finish()
        self._file.close()
        self.finished = True

    @property
    def chunks_total(self) -> int:
        """Chunks written so far plus the open one (what the finished file will hold)."""
        return self.chunks + (0 if self._chunk_opened_ns is None or self.finished else 1)

    @property
    def bytes_written(self) -> int:
        return self._file.tell()
