"""`pleura demo`: every site as its own process on loopback, recorded, then inspected.

Today the main job is the bring-up of the wire: the follower (echo, no physics yet), the
leader (scripted figure-eight) and the recorder run for a few seconds; the recording is then
inspected. Later issues fill in the simulated robot, anatomy, fixtures and the exam.
"""

from __future__ import annotations

import argparse
import signal
import socket
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("demo", help="run the main job on loopback and inspect it")
    parser.add_argument("--duration", type=float, default=5.0, help="seconds of teleoperation")
    parser.add_argument("--session", default="demo")
    parser.add_argument("--out", type=Path, default=Path("runs"), help="where runs are written")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--delay", default=None, help="inject a delay on the follower, e.g. 50ms")
    parser.add_argument("--headless", action="store_true", help="no GUI (the only mode so far)")
    parser.set_defaults(run=run)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_sites(
    session: str, hub: str, sites: list[str], procs: dict, timeout_s: float = 120.0
) -> bool:
    """Until every site's liveliness token is seen (a site loads its models first)."""
    from services.site.zenoh_config import TransportOptions, open_session

    options = TransportOptions(connect=[hub], listen=["tcp/127.0.0.1:0"])
    deadline = time.monotonic() + timeout_s
    with open_session(options) as zs:
        while time.monotonic() < deadline:
            if any(p.poll() is not None for p in procs.values()):
                return False
            alive = {
                str(r.ok.key_expr).rsplit("/", 1)[-1]
                for r in zs.liveliness().get(f"pleura/{session}/alive/*", timeout=1.0)
                if r.ok is not None
            }
            if set(sites) <= alive:
                return True
            time.sleep(0.2)
    return False


def _pleura(*args: str) -> list[str]:
    return [sys.executable, "-m", "services.cli", *args]


def run(args: argparse.Namespace) -> int:
    run_dir = args.out / f"demo-{datetime.now():%Y%m%d-%H%M%S}"
    run_dir.mkdir(parents=True, exist_ok=True)
    mcap = run_dir / "demo.mcap"
    hub = f"tcp/127.0.0.1:{_free_port()}"
    common = ["--session", args.session, "--seed", str(args.seed)]
    peer = ["--connect", hub, "--listen", "tcp/127.0.0.1:0"]
    follower_args = ["follower", *common, "--listen", hub]
    if args.delay:
        follower_args += ["--delay", args.delay]
    procs: dict[str, subprocess.Popen] = {}
    logs = {}

    def start(name: str, argv: list[str]) -> None:
        logs[name] = open(run_dir / f"{name}.log", "w")
        procs[name] = subprocess.Popen(_pleura(*argv), stdout=logs[name], stderr=subprocess.STDOUT)

    print(f"pleura demo: session {args.session!r} on {hub}, writing {run_dir}/")
    try:
        start("follower", follower_args)
        start("recorder", ["record", *common, *peer, "-o", str(mcap)])
        if not _wait_for_sites(args.session, hub, ["follower", "recorder"], procs):
            raise RuntimeError("the follower or the recorder did not come up; see the logs")
        start("leader", ["leader", *common, *peer, "--duration", str(args.duration)])
        t0 = time.monotonic()
        while procs["leader"].poll() is None:
            elapsed = time.monotonic() - t0
            print(f"\r  teleoperating: {elapsed:4.1f} / {args.duration:.1f} s", end="", flush=True)
            time.sleep(0.2)
        print()
        time.sleep(0.3)
    finally:
        for name in ("follower", "recorder", "leader"):
            proc = procs.get(name)
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for name, proc in procs.items():
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                print(f"  {name} did not stop on SIGTERM; killed")
        for log in logs.values():
            log.close()
    failed = {n: p.returncode for n, p in procs.items() if p.returncode not in (0, -signal.SIGTERM)}
    for name in ("leader", "follower", "recorder"):
        tail = (run_dir / f"{name}.log").read_text().strip().splitlines()[-2:]
        for line in tail:
            print(f"  [{name}] {line}")
    if failed:
        print(f"pleura demo: sites failed: {failed}; see the logs in {run_dir}/")
        return 1
    print(f"\npleura inspect {mcap}")
    inspect = subprocess.run(_pleura("inspect", str(mcap)), check=False)
    print(f"\nrecording: {mcap}")
    return inspect.returncode
