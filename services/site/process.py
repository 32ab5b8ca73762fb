"""Long-running site processes: stop cleanly on Ctrl-C and SIGTERM."""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable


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
