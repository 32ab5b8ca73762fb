"""`pleura inspect FILE.mcap`: channels, counts, rates, duration, largest gaps, metadata.

Reads the file sequentially with the tolerant reader, so an unfinished recording (killed
recorder) is inspected up to its last complete chunk and reported as such, with the
command that recovers it.
"""

from __future__ import annotations

import json
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Channel, Message, Metadata, Schema

from services.recorder.recovery import ReadState, read_records


@dataclass
class ChannelSummary:
    key: str
    schema: str
    message_encoding: str
    count: int = 0
    bytes: int = 0
    first_ns: int = 0
    last_ns: int = 0
    rate_hz: float = 0.0
    gaps: list[tuple[float, float]] = field(default_factory=list)
    """Largest gaps as (gap in ms, offset in s of the message ending it from the start)."""


@dataclass
class RecordingSummary:
    path: str
    size_bytes: int
    finished: bool
    stopped_at: int | None
    reason: str
    chunks: int
    messages: int
    start_ns: int
    end_ns: int
    channels: list[ChannelSummary]
    metadata: dict[str, dict[str, str]]

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.messages else 0.0

    def as_dict(self) -> dict[str, Any]:
        out = dict(self.__dict__)
        out["duration_s"] = self.duration_s
        out["channels"] = [dict(c.__dict__) for c in self.channels]
        return out


def merged_metadata(records: list[Metadata]) -> dict[str, dict[str, str]]:
    """Metadata records merged by name in file order (later values win)."""
    merged: dict[str, dict[str, str]] = {}
    for record in records:
        merged.setdefault(record.name, {}).update(record.metadata)
    return merged


def summarize(path: Path, gaps: int = 3) -> RecordingSummary:
    path = Path(path)
    state = ReadState()
    schemas: dict[int, str] = {}
    channels: dict[int, ChannelSummary] = {}
    times: dict[int, array] = {}
    for record in read_records(path, state):
        if isinstance(record, Message):
            summary = channels.get(record.channel_id)
            if summary is None:
                continue
            times[record.channel_id].append(record.log_time)
            summary.bytes += len(record.data)
        elif isinstance(record, Channel):
            if record.id not in channels:
                channels[record.id] = ChannelSummary(
                    record.topic, schemas.get(record.schema_id, ""), record.message_encoding
                )
                times[record.id] = array("q")
        elif isinstance(record, Schema):
            schemas[record.id] = record.name
    starts = [t[0] for t in times.values() if len(t)]
    start = min(starts) if starts else 0
    end = max((max(t) for t in times.values() if len(t)), default=0)
    for cid, summary in channels.items():
        stamps = np.sort(np.frombuffer(times[cid], dtype=np.int64))
        summary.count = int(stamps.size)
        if not stamps.size:
            continue
        summary.first_ns, summary.last_ns = int(stamps[0]), int(stamps[-1])
        if stamps.size > 1:
            span = (stamps[-1] - stamps[0]) / 1e9
            summary.rate_hz = (stamps.size - 1) / span if span > 0 else 0.0
            diffs = np.diff(stamps)
            top = np.argsort(diffs)[::-1][:gaps]
            summary.gaps = [
                (float(diffs[i] / 1e6), float((stamps[i + 1] - start) / 1e9)) for i in top
            ]
    return RecordingSummary(
        path=str(path),
        size_bytes=path.stat().st_size,
        finished=state.finished,
        stopped_at=state.stopped_at,
        reason=state.reason,
        chunks=state.chunks,
        messages=sum(c.count for c in channels.values()),
        start_ns=start,
        end_ns=end,
        channels=sorted(channels.values(), key=lambda c: (c.key, c.schema)),
        metadata=merged_metadata(state.metadata),
    )


def _clip(text: str, width: int) -> str:
    return text if width <= 0 or len(text) <= width else text[: width - 3] + "..."


def format_summary(summary: RecordingSummary, width: int = 160) -> str:
    lines = [
        f"File:       {summary.path} ({summary.size_bytes / 2**20:.2f} MiB)",
        "State:      "
        + (
            "finished, indexed"
            if summary.finished
            else f"NOT FINISHED: readable up to byte {summary.stopped_at} "
            f"({summary.reason}); recover with `pleura inspect --recover {summary.path}`"
        ),
        f"Duration:   {summary.duration_s:.3f} s",
        f"Messages:   {summary.messages} in {summary.chunks} chunks",
        f"Channels:   {len(summary.channels)}",
    ]
    if summary.channels:
        key_w = max(len(c.key) for c in summary.channels)
        schema_w = max(len(c.schema or c.message_encoding) for c in summary.channels)
        lines.append(
            f"  {'key':<{key_w}}  {'schema':<{schema_w}}  {'count':>8}  {'rate_hz':>9}  "
            "largest gaps (ms @ s)"
        )
        for c in summary.channels:
            gaps = ", ".join(f"{g:.1f} @ {t:.3f}" for g, t in c.gaps) or "-"
            lines.append(
                f"  {c.key:<{key_w}}  {c.schema or c.message_encoding:<{schema_w}}  "
                f"{c.count:>8}  {c.rate_hz:>9.1f}  {gaps}"
            )
    lines.append("Metadata:")
    for name, data in summary.metadata.items():
        lines.append(f"  {name}:")
        for key, value in data.items():
            lines.append(f"    {key}: {_clip(value, width)}")
    return "\n".join(lines)


def inspect_file(path: Path, *, as_json: bool = False, gaps: int = 3, width: int = 160) -> str:
    summary = summarize(path, gaps=gaps)
    if as_json:
        return json.dumps(summary.as_dict(), indent=2)
    return format_summary(summary, width=width)
