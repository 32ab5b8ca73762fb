"""Reading an MCAP file that was never finished, and rewriting it as an indexed one.

A recorder killed with SIGKILL leaves the header, the metadata records and every closed
chunk, then possibly half a chunk and no summary. `read_records` walks the file from the
start and stops cleanly at the first incomplete or corrupt record (chunk CRCs are checked),
so everything up to the last complete chunk is readable; `recover` writes those records to
a new file with the summary, statistics and indexes a finished recording has.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Attachment, Channel, Chunk, Footer, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer

from services import __version__
from services.recorder.mcap_sink import compression_type


@dataclass
class ReadState:
    """How far a sequential read got."""

    finished: bool = False
    """True when the footer was reached (the file was closed properly)."""
    chunks: int = 0
    stopped_at: int | None = None
    """Byte offset where reading stopped early, or None."""
    reason: str = ""
    messages: int = 0
    metadata: list[Metadata] = field(default_factory=list)


class _CountingFile:
    """A read-only file that knows its offset, so a stop can say where it happened."""

    def __init__(self, path: Path) -> None:
        self._file = open(path, "rb")  # closed by read_records
        self.offset = 0

    def read(self, n: int = -1) -> bytes:
        data = self._file.read(n)
        self.offset += len(data)
        if n > 0 and len(data) < n:  # a record cut short by the end of the file
            raise EndOfFile()
        return data

    def close(self) -> None:
        self._file.close()


def read_messages(path: Path, session: str | None = None) -> Iterator[tuple[str, Message]]:
    """(topic, message) of every message in file order, up to the last complete record;
    with `session`, only that session's keys (`pleura/{session}/...`)."""
    topics: dict[int, str] = {}
    prefix = None if session is None else f"pleura/{session}/"
    for record in read_records(Path(path)):
        if isinstance(record, Channel):
            topics[record.id] = record.topic
        elif isinstance(record, Message):
            topic = topics.get(record.channel_id, "")
            if prefix is None or topic.startswith(prefix):
                yield topic, record


def read_records(path: Path, state: ReadState | None = None) -> Iterator[McapRecord]:
    """Schemas, channels, messages, metadata and attachments in file order, up to the last
    complete record; `state` tells afterwards whether the file was complete."""
    state = state if state is not None else ReadState()
    source = _CountingFile(Path(path))
    reader = StreamReader(source, emit_chunks=True, validate_crcs=True)  # type: ignore[arg-type]
    records = reader.records
    try:
        while True:
            start = source.offset
            try:
                record = next(records)
            except StopIteration:
                break
            except (McapError, struct.error, EOFError, ValueError) as exc:
                state.stopped_at = start
                state.reason = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
                return
            if isinstance(record, Chunk):
                try:
                    inner = breakup_chunk(record, validate_crc=True)
                except Exception as exc:  # bad CRC, bad compressed data: a torn chunk
                    state.stopped_at = start
                    state.reason = f"corrupt chunk: {exc}"
                    return
                state.chunks += 1
                for item in inner:
                    if isinstance(item, Message):
                        state.messages += 1
                    yield item
            elif isinstance(record, Footer):
                state.finished = True
            else:
                if isinstance(record, Metadata):
                    state.metadata.append(record)
                elif isinstance(record, Message):
                    state.messages += 1
                yield record
    finally:
        source.close()


@dataclass
class RecoveryReport:
    source: Path
    output: Path
    messages: int
    chunks_read: int
    metadata: int
    was_finished: bool
    stopped_at: int | None
    reason: str
    lost_bytes: int

    def describe(self) -> str:
        if self.was_finished:
            head = "file was already finished; rewritten"
        else:
            head = (
                f"stopped at byte {self.stopped_at} ({self.reason}); "
                f"{self.lost_bytes} trailing bytes dropped"
            )
        return (
            f"{self.source} -> {self.output}: {self.messages} messages from "
            f"{self.chunks_read} complete chunks, {self.metadata} metadata records; {head}"
        )


def recover(source: Path, output: Path, compression: str = "zstd") -> RecoveryReport:
    """Rewrite the readable prefix of `source` into a finished, indexed MCAP `output`."""
    source, output = Path(source), Path(output)
    if source.resolve() == output.resolve():
        raise ValueError("recover writes a new file: give an output path other than the input")
    state = ReadState()
    schema_ids: dict[int, int] = {0: 0}
    channel_ids: dict[int, int] = {}
    metadata = 0
    with open(output, "wb") as stream:
        writer = Writer(stream, compression=compression_type(compression))
        writer.start(profile="", library=f"pleura-recover/{__version__}")
        for record in read_records(source, state):
            if isinstance(record, Schema):
                if record.id not in schema_ids:
                    schema_ids[record.id] = writer.register_schema(
                        record.name, record.encoding, record.data
                    )
            elif isinstance(record, Channel):
                if record.id not in channel_ids:
                    channel_ids[record.id] = writer.register_channel(
                        record.topic,
                        record.message_encoding,
                        schema_ids.get(record.schema_id, 0),
                        dict(record.metadata),
                    )
            elif isinstance(record, Message):
                channel = channel_ids.get(record.channel_id)
                if channel is not None:
                    writer.add_message(
                        channel,
                        record.log_time,
                        record.data,
                        record.publish_time,
                        record.sequence,
                    )
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
                metadata += 1
            elif isinstance(record, Attachment):
                writer.add_attachment(
                    record.create_time,
                    record.log_time,
                    record.name,
                    record.media_type,
                    record.data,
                )
        writer.add_metadata(
            "pleura.recovery",
            {
                "source": str(source),
                "was_finished": str(state.finished),
                "stopped_at": str(state.stopped_at),
                "reason": state.reason,
                "messages": str(state.messages),
            },
        )
        writer.finish()
    size = source.stat().st_size
    return RecoveryReport(
        source=source,
        output=output,
        messages=state.messages,
        chunks_read=state.chunks,
        metadata=metadata,
        was_finished=state.finished,
        stopped_at=state.stopped_at,
        reason=state.reason,
        lost_bytes=size - state.stopped_at if state.stopped_at is not None else 0,
    )
