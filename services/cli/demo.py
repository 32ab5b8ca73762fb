"""`pleura demo`: a whole simulated 4-point LUS exam, every site its own process on loopback.

The embedded default patient is synthesised once (ground truth + virtual captures, under
runs/subjects/default). The anatomy site fits it from its captures; the follower simulates the
iiwa against the ground truth's skin with the fixtures of the fitted model; the ultrasound
site images the ground truth; the leader's virtual operator examines the points while the
exam runner times them; the recorder writes everything. At the end: a table per point, the
recording inspected, and the figures (probe path over the ribs, reference vs constrained).
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from datetime import datetime
from pathlib import Path

from services.demo.stack import SiteProcesses, pleura_command


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("demo", help="run a simulated exam on loopback, then report")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="stop the exam after this many seconds (default: when every point is done)",
    )
    parser.add_argument("--points", default="all", help="all, a count, or names (R2,R4,L2,L4)")
    parser.add_argument("--session", default="demo")
    parser.add_argument("--out", type=Path, default=Path("runs"), help="where runs are written")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--delay", default=None, help="inject a delay on the follower, e.g. 50ms")
    parser.add_argument("--headless", action="store_true", help="no web GUI and no camera views")
    parser.add_argument("--gui-port", type=int, default=8080, help="the web GUI's HTTP port")
    parser.add_argument("--vf", choices=["on", "off"], default="on", help="virtual fixtures")
    parser.add_argument(
        "--profile", default="expert", help="virtual operator profile (naive, expert, or JSON)"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from services.exam.points import parse_points

    points = parse_points(args.points)
    run_dir = args.out / f"demo-{datetime.now():%Y%m%d-%H%M%S}"
    mcap = run_dir / "demo.mcap"
    subject = default_patient(args.out)
    stack = SiteProcesses(run_dir, args.session)
    common = ["--session", args.session, "--seed", str(args.seed)]
    peer = stack.peer_args
    follower = ["follower", *common, "--listen", stack.hub, "--vf", args.vf, "--skin", str(subject)]
    if args.delay:
        follower += ["--delay", args.delay]
    print(f"pleura demo: session {args.session!r} on {stack.hub}, writing {run_dir}/")
    result: dict | None = None
    with stack:
        stack.start("follower", follower)
        stack.start("recorder", ["record", *common, *peer, "-o", str(mcap)])
        fit = ["anatomy", *common, *peer, "--fit-captures", str(subject / "captures")]
        stack.start("anatomy", [*fit, "--subject", "default"])
        # Not niced here: the follower's loop is SCHED_FIFO, which no niceness touches, and a
        # niced ultrasound starved by the GUI and cameras misses frames and breaks the 2 s rule.
        ultrasound = ["us", *common, *peer, "--subject", str(subject), "--nice", "0"]
        stack.start("ultrasound", ultrasound)
        sites = ["follower", "recorder", "anatomy", "ultrasound"]
        if not args.headless:
            # 2 Hz, not 10: software rendering would otherwise starve the simulation on 2 cores.
            cameras = ["cameras", *common, *peer, "--skin", str(subject), "--rate", "2"]
            stack.start("cameras", cameras)
            gui = ["gui", *common, *peer, "--port", str(args.gui_port)]
            stack.start("gui", gui)
            sites += ["cameras", "gui"]
        if not stack.wait_alive(sites):
            return _failed(stack, "a site did not come up")
        if not args.headless:
            from services.cli.gui import gui_address

            print(f"  GUI: {gui_address('0.0.0.0', args.gui_port)} (open it in a browser)")
        print("  fitting the default patient from its captures ...", flush=True)
        fitted = stack.wait_log("anatomy", "anatomy: fitted", 300.0)
        if fitted is None:
            return _failed(stack, "the anatomy fit did not finish")
        print("  " + fitted.strip(), flush=True)
        if args.vf == "on":
            print("  the follower builds the fixtures of the fitted model ...", flush=True)
            model_id = stack.wait_fixtures(300.0)
            if model_id is None:
                return _failed(stack, "the follower did not load the fitted model's fixtures")
            print(f"  fixtures of model {model_id} active on the follower", flush=True)
        leader = ["leader", *common, *peer, "--device", "virtual-operator"]
        leader += ["--profile", args.profile, "--subject", str(subject)]
        leader += ["--exam", "--points", ",".join(points), "--vf", args.vf]
        if args.duration is not None:
            leader += ["--duration", str(args.duration)]
        stack.start("leader", leader)
        progress = ExamProgress(stack.hub, args.session, len(points))
        with progress:
            tty, shown_at, shown = sys.stdout.isatty(), 0.0, ""
            while stack.procs["leader"].poll() is None and not stack.failed():
                line = progress.line()
                if tty:
                    print("\r  " + line, end="", flush=True)
                elif time.monotonic() - shown_at > 10.0 or line[:60] != shown[:60]:
                    print("  " + line, flush=True)  # a log, not a terminal: new lines
                    shown_at, shown = time.monotonic(), line
                time.sleep(0.25)
            print(("\r  " if tty else "  ") + progress.line(), flush=True)
        result = progress.result
        time.sleep(0.5)  # the recorder's last samples
        codes = stack.stop()
    failed = {n: c for n, c in codes.items() if c not in (0, -15)}
    for name in ("leader", "follower", "ultrasound", "recorder", "anatomy", "cameras", "gui"):
        if name not in stack.procs:
            continue
        for line in stack.tail(name):
            print(f"  [{name}] {line}")
    if failed:
        print(f"pleura demo: sites failed: {failed}; see the logs in {run_dir}/")
        return 1
    if result is not None:
        (run_dir / "exam_result.json").write_text(json.dumps(result, indent=2))
        print()
        print(result_table(result, recorded_forces(mcap)))
    return _report(mcap, run_dir, subject)


def recorded_forces(mcap: Path) -> dict | None:
    """Each point's force peaks from the recording at 1 kHz, or None when it cannot say."""
    from services.recorder.point_forces import read_point_forces

    try:
        return read_point_forces(mcap)
    except (OSError, ValueError) as exc:
        print(f"  no force peaks from {mcap}: {exc}")
        return None


def _failed(stack: SiteProcesses, what: str) -> int:
    print(f"pleura demo: {what}; see the logs in {stack.run_dir}/")
    return 1


def _report(mcap: Path, run_dir: Path, subject: Path) -> int:
    import subprocess

    print(f"\npleura inspect {mcap}")
    inspect = subprocess.run(pleura_command("inspect", str(mcap)), check=False)
    path_png, fixtures_png = run_dir / "probe_path.png", run_dir / "fixtures.png"
    subprocess.run(
        pleura_command("plot", "path", str(mcap), "-o", str(path_png), "--subject", str(subject)),
        check=False,
    )
    subprocess.run(
        pleura_command("plot", "fixtures", str(mcap), "-o", str(fixtures_png)), check=False
    )
    print(
        f"\nrecording: {mcap}\nexam result: {run_dir / 'exam_result.json'}\n"
        f"probe path over the ribs: {path_png}\nreference vs constrained: {fixtures_png}\n"
        f"logs: {run_dir}/*.log"
    )
    return inspect.returncode


def result_table(result: dict, forces: dict | None = None) -> str:
    """One row per point: what the README's demo section explains. `forces`: point →
    PointForces from the recording (services/recorder/point_forces.py); without them the
    force columns show the exam runner's sampled peak and a dash."""
    header = (
        f"{'point':<16} {'time to valid':>13} {'failed':>6} {'in contact':>10} "
        f"{'in shadow':>9} {'VF activations':>14} {'force 50 ms':>11} {'max force':>9}"
    )
    rows = [header, "-" * len(header)]
    for p in result["points"]:
        ttv = "-" if p["time_to_valid_s"] is None else f"{p['time_to_valid_s']:.1f} s"
        peaks = (forces or {}).get(p["name"])
        held = "-" if peaks is None else f"{peaks.quasi_static_n:.1f} N"
        peak = p["max_force_n"] if peaks is None else peaks.impact_n
        rows.append(
            f"{p['name']:<16} {ttv:>13} {'yes' if p['failed'] else 'no':>6} "
            f"{p['time_in_contact_s']:>8.1f} s {p['time_in_shadow_s']:>7.1f} s "
            f"{p['vf_activations']:>14d} {held:>11} {peak:>7.1f} N"
        )
    rows.append("-" * len(header))
    vf = "on" if result["vf_enabled"] else "off"
    rows.append(
        f"total {result['total_s']:.1f} s (misses count {result['budget_s']:.0f} s + "
        f"{result['miss_penalty_s']:.0f} s), {result['failures']} failed, VF {vf}"
        + (", aborted" if result.get("aborted") else "")
    )
    return "\n".join(rows)


class ExamProgress:
    """Listens to the exam's events, result and ultrasound frames for the live line."""

    def __init__(self, hub: str, session: str, n_points: int) -> None:
        from schemas import SessionKeys

        self.hub = hub
        self.keys = SessionKeys(session)
        self.n_points = n_points
        self.result: dict | None = None
        self._point = "-"
        self._index = 0
        self._point_t0 = time.monotonic()
        self._last_event = "waiting for the leader"
        self._contact = False
        self._visible = 0.0
        self._valid = False
        self._lock = threading.Lock()

    def __enter__(self) -> ExamProgress:
        from services.site.zenoh_config import TransportOptions, open_session

        options = TransportOptions(connect=[self.hub], listen=["tcp/127.0.0.1:0"])
        self._session = open_session(options)
        zs = self._session.__enter__()
        self._subs = [
            zs.declare_subscriber(self.keys.exam_events, self._on_event),
            zs.declare_subscriber(self.keys.exam_result, self._on_result),
            zs.declare_subscriber(self.keys.follower_us, self._on_us),
        ]
        return self

    def __exit__(self, *exc) -> None:
        for sub in self._subs:
            sub.undeclare()
        self._session.__exit__(*exc)

    def _on_event(self, sample) -> None:
        from schemas import ExamEvent, PayloadError, decode

        try:
            event = decode(sample.payload.to_bytes(), ExamEvent)
        except PayloadError:
            return
        with self._lock:
            if event.kind == "exam.point_started":
                self._point = event.point or "-"
                self._index = int(event.values.get("index", 0)) + 1
                self._point_t0 = time.monotonic()
            if event.kind.startswith(("exam.", "safety.")):
                self._last_event = event.kind + (f" {event.point}" if event.point else "")

    def _on_result(self, sample) -> None:
        import ormsgpack

        fields = ormsgpack.unpackb(sample.payload.to_bytes())
        self.result = {k: v for k, v in fields.items() if not k.startswith("_")}

    def _on_us(self, sample) -> None:
        import ormsgpack

        fields = ormsgpack.unpackb(sample.payload.to_bytes())
        self._contact = bool(fields.get("in_contact"))
        self._visible = float(fields.get("pleura_visible_fraction", 0.0))
        self._valid = bool(fields.get("valid"))

    def line(self) -> str:
        with self._lock:
            elapsed = time.monotonic() - self._point_t0 if self._index else 0.0
            image = (
                f"pleura {100 * self._visible:3.0f} % visible{' VALID' if self._valid else ''}"
                if self._contact
                else "no contact"
            )
            return (
                f"point {self._index}/{self.n_points} {self._point:<15} {elapsed:5.1f} s | "
                f"{image:<26} | {self._last_event:<34}"
            )


def default_patient(out: Path) -> Path:
    """The embedded default patient's ground truth and captures (made once, then reused)."""
    import subprocess

    folder = out / "subjects" / "default"
    if not (folder / "captures" / "captures.json").exists():
        print("  synthesising the default patient (first run only) ...", flush=True)
        subprocess.run(
            pleura_command("anatomy", "synth", "--subject", "default", "-o", str(folder)),
            check=True,
        )
    return folder
