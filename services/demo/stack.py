"""The whole simulated stack as separate processes on loopback: start, watch, stop.

`pleura demo`, `pleura bench teleop` and the end-to-end test all run the same sites the same
way: the follower listens on a free loopback port (the hub), every other site connects to it,
each writes its own log, and stopping sends SIGTERM so each site closes its session and
files cleanly.
"""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

from services.site.process import pleura_command, stop_child
from services.site.zenoh_config import TransportOptions, free_loopback_port, open_session

STOP_ORDER = ("leader", "ultrasound", "follower", "anatomy", "recorder")
"""The recorder stops last so it records everyone's last words."""


class SiteProcesses:
    """Named site processes of one session, each logging to `run_dir/NAME.log`."""

    def __init__(self, run_dir: Path, session: str) -> None:
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.session = session
        self.hub = f"tcp/127.0.0.1:{free_loopback_port()}"
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs: dict[str, object] = {}

    @property
    def peer_args(self) -> list[str]:
        """Site flags of a process that joins the hub."""
        return ["--connect", self.hub, "--listen", "tcp/127.0.0.1:0"]

    def log_path(self, name: str) -> Path:
        return self.run_dir / f"{name}.log"

    def start(self, name: str, argv: list[str]) -> subprocess.Popen:
        log = open(self.log_path(name), "w")  # closed in stop()
        self._logs[name] = log
        proc = subprocess.Popen(pleura_command(*argv), stdout=log, stderr=subprocess.STDOUT)
        self.procs[name] = proc
        return proc

    def failed(self) -> list[str]:
        """Sites that exited on their own with an error."""
        return [n for n, p in self.procs.items() if p.poll() not in (None, 0, -signal.SIGTERM)]

    def any_exited(self, but: tuple[str, ...] = ()) -> bool:
        return any(p.poll() is not None for n, p in self.procs.items() if n not in but)

    def wait_alive(self, sites: list[str], timeout_s: float = 120.0) -> bool:
        """Until every site's liveliness token is seen (sites load their models first)."""
        options = TransportOptions(connect=[self.hub], listen=["tcp/127.0.0.1:0"])
        deadline = time.monotonic() + timeout_s
        with open_session(options) as zs:
            while time.monotonic() < deadline:
                if self.any_exited():
                    return False
                alive = {
                    str(r.ok.key_expr).rsplit("/", 1)[-1]
                    for r in zs.liveliness().get(f"pleura/{self.session}/alive/*", timeout=1.0)
                    if r.ok is not None
                }
                if set(sites) <= alive:
                    return True
                time.sleep(0.2)
        return False

    def wait_log(self, name: str, text: str, timeout_s: float) -> str | None:
        """The first line of NAME's log containing `text`, waiting up to `timeout_s`."""
        deadline = time.monotonic() + timeout_s
        path = self.log_path(name)
        while time.monotonic() < deadline:
            if path.exists():
                for line in path.read_text(errors="replace").splitlines():
                    if text in line:
                        return line
            if self.any_exited():
                return None
            time.sleep(0.3)
        return None

    def wait_fixtures(self, timeout_s: float) -> str | None:
        """The model id once the follower's VF status names one (its fixtures are built)."""
        import ormsgpack

        from schemas.batch import payloads_in

        seen: list[str] = []

        def on_vf(sample) -> None:
            newest = payloads_in(sample.payload.to_bytes())[-1]
            model_id = ormsgpack.unpackb(newest).get("model_id")
            if model_id:
                seen.append(model_id)

        options = TransportOptions(connect=[self.hub], listen=["tcp/127.0.0.1:0"])
        deadline = time.monotonic() + timeout_s
        with open_session(options) as zs:
            sub = zs.declare_subscriber(f"pleura/{self.session}/follower/vf", on_vf)
            while time.monotonic() < deadline and not seen and not self.any_exited():
                time.sleep(0.2)
            sub.undeclare()
        return seen[-1] if seen else None

    def wait_exit(self, name: str, timeout_s: float | None = None) -> int | None:
        try:
            return self.procs[name].wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, timeout_s: float = 15.0) -> dict[str, int | None]:
        """SIGTERM in STOP_ORDER (then any others), kill what does not stop; close logs."""
        order = [n for n in STOP_ORDER if n in self.procs]
        order += [n for n in self.procs if n not in order]
        for name in order:
            stop_child(self.procs[name], timeout_s)
        for log in self._logs.values():
            log.close()  # type: ignore[attr-defined]
        return {n: p.returncode for n, p in self.procs.items()}

    def tail(self, name: str, lines: int = 2) -> list[str]:
        path = self.log_path(name)
        if not path.exists():
            return []
        return path.read_text(errors="replace").strip().splitlines()[-lines:]

    def __enter__(self) -> SiteProcesses:
        return self

    def __exit__(self, *exc) -> None:
        if any(p.poll() is None for p in self.procs.values()):
            self.stop()
