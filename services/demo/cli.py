"""`pleura demo`: every site as its own process on loopback, recorded, then inspected.

As much of the main job as is built: the embedded default patient is synthesised (ground
truth + virtual captures, cached under runs/subjects/default); the anatomy site fits it from
its captures and publishes the model; the follower simulates the iiwa in front of the ground
truth's skin with the fixtures on the fitted model; the leader (a scripted figure-eight in
front of the chest) and the recorder run for `--duration` seconds; then the recording is
inspected and the fixtures figure drawn. The leader's virtual operator, the ultrasound and the
exam runner come with later issues.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

from services.site.zenoh_config import free_loopback_port


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("demo", help="run the main job on loopback and inspect it")
    parser.add_argument("--duration", type=float, default=5.0, help="seconds of teleoperation")
    parser.add_argument("--session", default="demo")
    parser.add_argument("--out", type=Path, default=Path("runs"), help="where runs are written")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--delay", default=None, help="inject a delay on the follower, e.g. 50ms")
    parser.add_argument("--headless", action="store_true", help="no GUI (the only mode so far)")
    parser.add_argument("--vf", choices=["on", "off"], default="on", help="virtual fixtures")
    parser.add_argument(
        "--no-patient",
        action="store_true",
        help="skip the anatomy site (built-in analytic chest, no fixtures model)",
    )
    parser.set_defaults(run=run)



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
    hub = f"tcp/127.0.0.1:{free_loopback_port()}"
    common = ["--session", args.session, "--seed", str(args.seed)]
    peer = ["--connect", hub, "--listen", "tcp/127.0.0.1:0"]
    follower_args = ["follower", *common, "--listen", hub, "--vf", args.vf]
    subject_dir = None
    if not args.no_patient:
        subject_dir = _default_patient(args.out)
        follower_args += ["--skin", str(subject_dir)]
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
        needed = ["follower", "recorder"]
        if subject_dir is not None:
            fit = ["anatomy", *common, *peer, "--fit-captures", str(subject_dir / "captures")]
            start("anatomy", [*fit, "--subject", "default"])
            needed.append("anatomy")
        if not _wait_for_sites(args.session, hub, needed, procs):
            raise RuntimeError("a site did not come up; see the logs")
        if subject_dir is not None:
            print("  fitting the default patient from its captures ...", flush=True)
            if not _wait_for_log(run_dir / "anatomy.log", "anatomy: fitted", procs, 300.0):
                raise RuntimeError("the anatomy fit did not finish; see anatomy.log")
            print("  " + _last_line(run_dir / "anatomy.log", "anatomy: fitted"), flush=True)
            print("  the follower builds the fixtures of the fitted model ...", flush=True)
            if args.vf == "on" and not _wait_for_fixtures(args.session, hub, procs, 300.0):
                raise RuntimeError("the follower did not load the fitted model's fixtures")
        start("leader", ["leader", *common, *peer, "--duration", str(args.duration)])
        t0 = time.monotonic()
        while procs["leader"].poll() is None:
            elapsed = time.monotonic() - t0
            print(f"\r  teleoperating: {elapsed:4.1f} / {args.duration:.1f} s", end="", flush=True)
            time.sleep(0.2)
        print()
        time.sleep(0.3)
    finally:
        for name in ("follower", "recorder", "leader", "anatomy"):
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
    for name in [n for n in ("leader", "follower", "recorder", "anatomy") if n in procs]:
        tail = (run_dir / f"{name}.log").read_text().strip().splitlines()[-2:]
        for line in tail:
            print(f"  [{name}] {line}")
    if failed:
        print(f"pleura demo: sites failed: {failed}; see the logs in {run_dir}/")
        return 1
    print(f"\npleura inspect {mcap}")
    inspect = subprocess.run(_pleura("inspect", str(mcap)), check=False)
    plot = run_dir / "fixtures.png"
    subprocess.run(_pleura("plot", "fixtures", str(mcap), "-o", str(plot)), check=False)
    print(f"\nrecording: {mcap}\nfixtures figure: {plot}\nlogs: {run_dir}/*.log")
    return inspect.returncode


def _default_patient(out: Path) -> Path:
    """The embedded default patient's ground truth and captures (made once, then reused)."""
    folder = out / "subjects" / "default"
    if not (folder / "captures" / "captures.json").exists():
        print("  synthesising the default patient (first run only) ...", flush=True)
        subprocess.run(
            _pleura("anatomy", "synth", "--subject", "default", "-o", str(folder)), check=True
        )
    return folder


def _wait_for_fixtures(session: str, hub: str, procs: dict, timeout_s: float) -> bool:
    """Until the follower's VF status names a model."""
    import ormsgpack

    from services.site.zenoh_config import TransportOptions, open_session

    seen: list[str] = []

    def on_vf(sample) -> None:
        model_id = ormsgpack.unpackb(sample.payload.to_bytes()).get("model_id")
        if model_id:
            seen.append(model_id)

    options = TransportOptions(connect=[hub], listen=["tcp/127.0.0.1:0"])
    deadline = time.monotonic() + timeout_s
    with open_session(options) as zs:
        zs.declare_subscriber(f"pleura/{session}/follower/vf", on_vf)
        while time.monotonic() < deadline and not seen:
            if any(p.poll() is not None for p in procs.values()):
                return False
            time.sleep(0.2)
    if seen:
        print(f"  fixtures of model {seen[-1]} active on the follower", flush=True)
    return bool(seen)


def _wait_for_log(path: Path, text: str, procs: dict, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text(errors="replace"):
            return True
        if any(p.poll() is not None for p in procs.values()):
            return False
        time.sleep(0.5)
    return False


def _last_line(path: Path, text: str) -> str:
    lines = [line for line in path.read_text(errors="replace").splitlines() if text in line]
    return lines[-1] if lines else ""
