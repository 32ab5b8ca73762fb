"""Helpers of the recorder tests: ports, endpoints, CLI subprocesses, streams, MCAP reading."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh
from mcap.reader import make_reader

from services.site.zenoh_config import TransportOptions

REPO = Path(__file__).resolve().parents[2]


def free_port() -> int:
    """A loopback TCP port nobody listens on now (unique per call within this run)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def hub(port: int) -> TransportOptions:
    return TransportOptions(mode="peer", listen=[f"tcp/127.0.0.1:{port}"])


def spoke(port: int) -> TransportOptions:
    return TransportOptions(
        mode="peer", connect=[f"tcp/127.0.0.1:{port}"], listen=["tcp/127.0.0.1:0"]
    )


def endpoint_args(port: int) -> list[str]:
    return ["--connect", f"tcp/127.0.0.1:{port}", "--listen", "tcp/127.0.0.1:0"]


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "services.cli", *args]


def run_cli(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        cli(*args), cwd=REPO, capture_output=True, text=True, timeout=timeout, env=_env()
    )


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


class CliProcess:
    """A long-running `pleura VERB` subprocess whose stdout is collected line by line."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen(
            cli(*args), cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env=_env(),
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for_line(self, text: str, timeout: float = 20.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in list(self.lines):
                if text in line:
                    return line
            if self.proc.poll() is not None:
                break
            time.sleep(0.02)
        raise AssertionError(f"no line with {text!r}; stdout {self.lines}; "
                             f"stderr {self.stderr_now()}")

    def stderr_now(self) -> str:
        if self.proc.poll() is None or self.proc.stderr is None:
            return "(running)"
        return self.proc.stderr.read()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 30.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise
        self._reader.join(timeout=5)
        return rc

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=10)

    def wait(self, timeout: float = 60.0) -> int:
        rc = self.proc.wait(timeout=timeout)
        self._reader.join(timeout=5)
        return rc


def wait_alive(session: zenoh.Session, key: str, timeout: float = 15.0) -> None:
    """Until a liveliness token on `key` is visible from `session`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if any(r.ok is not None for r in session.liveliness().get(key, timeout=0.5)):
            return
        time.sleep(0.05)
    raise AssertionError(f"no liveliness token on {key}")


def paced(count: int, rate_hz: float, body: Any) -> None:
    """Call body(i) for i < count on an absolute schedule at rate_hz."""
    period = int(1e9 / rate_hz)
    start = time.monotonic_ns() + period
    for i in range(count):
        target = start + i * period
        while True:
            remaining = target - time.monotonic_ns()
            if remaining <= 0:
                break
            time.sleep(remaining / 1e9 if remaining > 200_000 else 0)
        body(i)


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
