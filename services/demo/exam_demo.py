"""A whole simulated 4-point LUS exam, every site its own process on loopback.

The embedded default patient is synthesised once (ground truth + virtual captures, under
OUT/subjects/default). The anatomy site fits it from its captures; the follower simulates the
iiwa against the ground truth's skin with the fixtures of the fitted model; the ultrasound
site images the ground truth; the leader's virtual operator examines the points while the
exam runner times them; the recorder writes everything. At the end: a table per point, the
recording inspected, and the figures (probe path over the ribs, reference vs constrained).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from services.demo.default_patient import default_patient
from services.demo.progress_line import ProgressLine
from services.demo.result_table import recorded_forces, result_table
from services.demo.stack import SiteProcesses
from services.exam.points import parse_points
from services.gui.launcher import gui_address
from services.recorder.inspect_mcap import inspect_file
from services.recorder.recording_figures import draw_fixtures_figure, draw_probe_path_figure


@dataclass
class DemoConfig:
    """What `pleura demo` runs (its flags, one field each)."""

    duration: float | None = None
    """Stop the exam after this many seconds (None: when every point is done)."""
    points: str = "all"
    session: str = "demo"
    out: Path = Path("runs")
    seed: int = 0
    delay: str | None = None
    """A delay injected on the follower, e.g. "50ms"."""
    headless: bool = False
    """No web GUI and no camera views."""
    gui_port: int = 8080
    vf: str = "on"
    profile: str = "expert"


def run_demo(config: DemoConfig) -> int:
    """Run the whole exam; 0 when every site ended cleanly and the report was written."""
    points = parse_points(config.points)
    run_dir = config.out / f"demo-{datetime.now():%Y%m%d-%H%M%S}"
    mcap = run_dir / "demo.mcap"
    subject = default_patient(config.out)
    stack = SiteProcesses(run_dir, config.session)
    common = ["--session", config.session, "--seed", str(config.seed)]
    peer = stack.peer_args
    follower = ["follower", *common, "--listen", stack.hub, "--vf", config.vf]
    follower += ["--skin", str(subject)]
    if config.delay:
        follower += ["--delay", config.delay]
    print(f"pleura demo: session {config.session!r} on {stack.hub}, writing {run_dir}/")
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
        if not config.headless:
            # 2 Hz, not 10: software rendering would otherwise starve the simulation on 2 cores.
            cameras = ["cameras", *common, *peer, "--skin", str(subject), "--rate", "2"]
            stack.start("cameras", cameras)
            gui = ["gui", *common, *peer, "--port", str(config.gui_port)]
            stack.start("gui", gui)
            sites += ["cameras", "gui"]
        if not stack.wait_alive(sites):
            return _failed(stack, "a site did not come up")
        if not config.headless:
            print(f"  GUI: {gui_address('0.0.0.0', config.gui_port)} (open it in a browser)")
        print("  fitting the default patient from its captures ...", flush=True)
        fitted = stack.wait_log("anatomy", "anatomy: fitted", 300.0)
        if fitted is None:
            return _failed(stack, "the anatomy fit did not finish")
        print("  " + fitted.strip(), flush=True)
        if config.vf == "on":
            print("  the follower builds the fixtures of the fitted model ...", flush=True)
            model_id = stack.wait_fixtures(300.0)
            if model_id is None:
                return _failed(stack, "the follower did not load the fitted model's fixtures")
            print(f"  fixtures of model {model_id} active on the follower", flush=True)
        leader = ["leader", *common, *peer, "--device", "virtual-operator"]
        leader += ["--profile", config.profile, "--subject", str(subject)]
        leader += ["--exam", "--points", ",".join(points), "--vf", config.vf]
        if config.duration is not None:
            leader += ["--duration", str(config.duration)]
        stack.start("leader", leader)
        progress = ProgressLine(stack.hub, config.session, len(points))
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


def _failed(stack: SiteProcesses, what: str) -> int:
    print(f"pleura demo: {what}; see the logs in {stack.run_dir}/")
    return 1


def _report(mcap: Path, run_dir: Path, subject: Path) -> int:
    """The recording inspected and its two figures drawn; 1 if any of it failed."""
    print(f"\npleura inspect {mcap}")
    failed = 0
    try:
        print(inspect_file(mcap))
    except (OSError, ValueError) as exc:
        print(f"  cannot inspect {mcap}: {exc}")
        failed = 1
    path_png, fixtures_png = run_dir / "probe_path.png", run_dir / "fixtures.png"
    for draw in (
        lambda: draw_probe_path_figure(mcap, path_png, subject),
        lambda: draw_fixtures_figure(mcap, fixtures_png),
    ):
        try:
            print(draw())
        except (OSError, ValueError) as exc:
            print(f"  a figure was not drawn: {exc}")
            failed = 1
    print(
        f"\nrecording: {mcap}\nexam result: {run_dir / 'exam_result.json'}\n"
        f"probe path over the ribs: {path_png}\nreference vs constrained: {fixtures_png}\n"
        f"logs: {run_dir}/*.log"
    )
    return failed
