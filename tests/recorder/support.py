"""Helpers of the recorder tests: ports, endpoints, CLI subprocesses, streams, MCAP reading."""

from __future__ import annotations

import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import zenoh
from mcap.reader import make_reader
from mcap.records import Metadata
from pleura_testing import (  # noqa: F401 (the recorder tests' helpers, in one place)
    CliProcess,
    cli_env,
    free_port,
    paced,
    pleura_argv,
    wait_alive,
)

from services.recorder.recovery import read_messages, read_records
from services.site.zenoh_config import TransportOptions


def hub(port: int) -> TransportOptions:
    return TransportOptions(mode="peer", listen=[f"tcp/127.0.0.1:{port}"])


def spoke(port: int) -> TransportOptions:
    return TransportOptions(
        mode="peer", connect=[f"tcp/127.0.0.1:{port}"], listen=["tcp/127.0.0.1:0"]
    )


def endpoint_args(port: int) -> list[str]:
    return ["--connect", f"tcp/127.0.0.1:{port}", "--listen", "tcp/127.0.0.1:0"]


def run_cli(*args: str, cwd: Path, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    """`pleura ARGS` to its end, run in `cwd` (a temporary directory)."""
    return subprocess.run(
        pleura_argv(*args), cwd=cwd, capture_output=True, text=True, timeout=timeout,
        env=cli_env(),
    )  # fmt: skip


def written_so_far(path: Path, key: str) -> list[bytes]:
    """The payloads on `key` a recorder still writing has put in its file so far (up to its
    last closed chunk)."""
    return [message.data for topic, message in read_messages(path) if topic == key]


def metadata_so_far(path: Path) -> dict[str, dict[str, str]]:
    """The metadata records a recorder still writing has put in its file so far (it writes
    each one at once, outside the chunks), merged by name."""
    merged: dict[str, dict[str, str]] = {}
    for record in read_records(path):
        if isinstance(record, Metadata):
            merged.setdefault(record.name, {}).update(record.metadata)
    return merged


@dataclass
class Got:
    key: str
    payload: bytes
    recv_ns: int


class Collector:
    """A raw Zenoh subscriber that keeps (key, payload bytes, receive time) of each sample."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self.got: list[Got] = []
        self._sub = session.declare_subscriber(key, self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        now = time.monotonic_ns()
        self.got.append(Got(str(sample.key_expr), sample.payload.to_bytes(), now))


def recorded(path: Path) -> list[tuple[str, bytes, int]]:
    """(key, payload, log_time) of every message of a finished file, in log-time order."""
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        return [
            (channel.topic, message.data, message.log_time)
            for _, channel, message in reader.iter_messages(log_time_order=True)
        ]


def metadata(path: Path) -> dict[str, dict[str, str]]:
    merged: dict[str, dict[str, str]] = {}
    with open(path, "rb") as stream:
        for record in make_reader(stream).iter_metadata():
            merged.setdefault(record.name, {}).update(record.metadata)
    return merged
