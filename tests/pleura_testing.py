"""Helpers for tests (importable as `pleura_testing`: tests/ is on the test path)."""

from __future__ import annotations

import time
from collections.abc import Callable

from services.site.zenoh_config import free_loopback_port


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
