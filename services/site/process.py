"""Long-running site processes: stop cleanly on Ctrl-C and SIGTERM, and stop child sites."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
from collections.abc import Callable


def pleura_command(*args: str) -> list[str]:
    """The command line of `pleura ARGS` for a child site run by this interpreter."""
    return [sys.executable, "-m", "services.cli", *args]


def on_stop_signal(stop: Callable[[], None]) -> threading.Event:
    """Call `stop` on the first SIGINT/SIGTERM; a second one exits at once."""
    stopped = threading.Event()

    def handler(signum: int, frame: object) -> None:
        if stopped.is_set():
            raise KeyboardInterrupt
        stopped.set()
        stop()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stopped


def stop_child(proc: subprocess.Popen, timeout_s: float) -> int:
    """SIGTERM a child site (a site stops cleanly on it), SIGKILL it if it has not exited
    within `timeout_s`; its exit code."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()
