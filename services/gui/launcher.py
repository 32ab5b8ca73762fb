"""Start `pleura gui` as a child process of another site (the leader, the demo).

A child process, not a thread: the GUI's websocket, image decoding and scene updates then
never hold the 1 kHz loop's interpreter lock.
"""

from __future__ import annotations

import subprocess

from services.site.process import pleura_command, stop_child


def gui_address(host: str, port: int) -> str:
    """The address to open in a browser for a GUI served on `host`:`port`."""
    shown = "localhost" if host in ("0.0.0.0", "::", "") else host
    return f"http://{shown}:{port}"


def gui_command(session: str, port: int, connect: list[str], extra: list[str] = ()) -> list[str]:
    argv = pleura_command("gui", "--session", session, "--port", str(port))
    for endpoint in connect:
        argv += ["--connect", endpoint]
    argv += ["--listen", "tcp/127.0.0.1:0", *extra]
    return argv


class GuiProcess:
    def __init__(self, argv: list[str], log=None) -> None:
        self.argv = argv
        self.log = log
        self.proc: subprocess.Popen | None = None

    def start(self) -> GuiProcess:
        # Default: the parent's output, so the GUI's own line (the address it serves, which
        # differs from the one asked for when that port is busy) shows in the site's log.
        self.proc = subprocess.Popen(self.argv, stdout=self.log, stderr=subprocess.STDOUT)
        return self

    def stop(self, timeout_s: float = 10.0) -> int | None:
        return None if self.proc is None else stop_child(self.proc, timeout_s)
