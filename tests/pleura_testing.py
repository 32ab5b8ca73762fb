"""Helpers for tests (importable as `pleura_testing`: tests/ is on the test path).

Tests wait on conditions, not on fixed sleeps: `wait_for` a predicate (a sample arrived, a
counter reached a value), `wait_subscribed` / `wait_queryable` / `wait_alive` for what Zenoh
declarations make known between sites, `CliProcess.wait_for_line` for a process's output.
Where a test observes a duration on purpose (nothing happens during a window, a count over
a window) it says so with `observe_for`; a sender keeps a rate with `paced`.
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh

from services.site.process import pleura_command
from services.site.zenoh_config import free_loopback_port

REPO = Path(__file__).resolve().parents[1]
"""The repository: tests read from it (code, deploy/ files) and never write into it."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    return free_loopback_port()


def wait_for(predicate: Callable[[], bool], timeout_s: float = 5.0, step_s: float = 0.01) -> bool:
    """Poll `predicate` until it holds or the timeout passes; returns its last value."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step_s)
    return bool(predicate())


def observe_for(seconds: float) -> None:
    """Let `seconds` pass on purpose: a window the test observes (that nothing happens in
    it, what a loop misses or a stream delivers over it). Never a guess at how long
    something takes: wait for that with `wait_for`."""
    time.sleep(seconds)


def paced(count: int, rate_hz: float, body: Callable[[int], Any]) -> None:
    """Call body(i) for i < count on an absolute schedule at rate_hz (a sender's rate)."""
    period = int(1e9 / rate_hz)
    start = time.monotonic_ns() + period
    for i in range(count):
        target = start + i * period
        while (remaining := target - time.monotonic_ns()) > 0:
            time.sleep(remaining / 1e9 if remaining > 200_000 else 0)
        body(i)


def wait_subscribed(session: zenoh.Session, key: str, timeout_s: float = 5.0) -> bool:
    """Until `session` knows a subscriber matching `key` (its own or another site's): a
    sample put on `key` from then on reaches it. Ask before the sender subscribes to the
    key itself, which would match at once."""
    probe = session.declare_publisher(key)
    try:
        return wait_for(lambda: probe.matching_status.matching, timeout_s)
    finally:
        probe.undeclare()


def wait_queryable(session: zenoh.Session, key: str, timeout_s: float = 5.0) -> bool:
    """Until `session` knows a queryable matching `key`: a query from then on reaches it."""
    probe = session.declare_querier(key)
    try:
        return wait_for(lambda: probe.matching_status.matching, timeout_s)
    finally:
        probe.undeclare()


def alive(session: zenoh.Session, key: str) -> bool:
    """Whether a liveliness token on `key` is visible from `session` now."""
    return any(r.ok is not None for r in session.liveliness().get(key, timeout=0.5))


def wait_alive(session: zenoh.Session, key: str, timeout_s: float = 15.0) -> None:
    """Until a liveliness token on `key` is visible from `session` (a site is up)."""
    if not wait_for(lambda: alive(session, key), timeout_s, 0.05):
        raise AssertionError(f"no liveliness token on {key}")


def wait_declarations(
    declaring: zenoh.Session, seeing: zenoh.Session, timeout_s: float = 5.0
) -> None:
    """Until what `declaring` has declared so far (subscribers, queryables, tokens) is known
    to `seeing`. One session's declarations travel in order: a token declared last and seen
    means the others were too (where several sites subscribe, `wait_subscribed` cannot say
    whose subscriber it saw)."""
    key = f"pleura/test-marks/{uuid.uuid4().hex}"
    token = declaring.liveliness().declare_token(key)
    try:
        wait_alive(seeing, key, timeout_s)
    finally:
        token.undeclare()


def pleura_argv(*args: str) -> list[str]:
    """The command line of `pleura ARGS` run by this interpreter."""
    return pleura_command(*args)


def cli_env() -> dict[str, str]:
    """The environment of a `pleura` subprocess: the repository importable, unbuffered."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


class CliProcess:
    """A long-running `pleura VERB` subprocess whose stdout is collected line by line. It
    runs in `cwd` (a temporary directory: whatever it writes by default lands there)."""

    def __init__(self, *args: str, cwd: Path, stderr: int = subprocess.PIPE) -> None:
        self.proc = subprocess.Popen(
            pleura_argv(*args), cwd=cwd, stdout=subprocess.PIPE, stderr=stderr, text=True,
            env=cli_env(),
        )  # fmt: skip
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for_line(self, text: str, timeout: float = 20.0) -> str:
        """The first line of its output holding `text`, once it is printed."""
        found: list[str] = []

        def printed() -> bool:
            found.extend(line for line in list(self.lines) if text in line)
            return bool(found) or self.proc.poll() is not None

        wait_for(printed, timeout, 0.02)
        if found:
            return found[0]
        raise AssertionError(
            f"no line with {text!r}; stdout {self.lines}; stderr {self.stderr_now()}"
        )

    def stderr_now(self) -> str:
        if self.proc.poll() is None or self.proc.stderr is None:
            return "(running)"
        return self.proc.stderr.read()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 30.0) -> int:
        """Send `sig`, wait for the exit; its return code."""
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
