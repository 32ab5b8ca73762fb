"""`pleura bench study`: how fast the study's lockstep stack runs, and the live loop with the GUI.

1. One exam point (R2, expert, VF on) on the default patient, every site a process on the
   lockstep clock, as `pleura study` runs a trial (quantum 5, lookahead 10 cycles):
   sim_speedup = simulated seconds of the exam per wall second, from the follower's first
   tick to the leader's exit (target ≥ 2; the sites' start-up is not in it). The same
   without the recorder, and the plain lockstep (quantum 1, lookahead 1: the sites take
   turns every cycle) as the baseline of the ratio.
2. The exam live (wall clock) for `seconds` (its points in order, from R2, as `pleura bench
   teleop` runs it: one point alone is done in about 10 s, too short a window for a miss
   rate of 0.1 %), with the web GUI process (`pleura gui`) subscribed to the session and
   open in headless Chromium (the scene drawn, its panels live) from before the leader
   starts to after it ends: follower_miss_pct_with_gui from the follower's 1 Hz loop
   statistics in the recording while the leader ran. Without
   Chromium (headless_browser.available()) the GUI process runs with no browser, and the
   JSON says so (`gui_in_chromium`: false).
Last line: JSON {sim_speedup, follower_miss_pct_with_gui, gui_in_chromium, live_cycles,
plain_sim_speedup, ratio_to_plain, sim_speedup_unrecorded, quantum, lookahead}.
"""

from __future__ import annotations

import importlib.util
import json
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

from services.bench.teleop import loop_windows
from services.demo.default_patient import default_patient, fitted_model
from services.demo.stack import SiteProcesses
from services.site.zenoh_config import free_loopback_port
from services.study.trial_run import LOCKSTEP_LOOKAHEAD, LOCKSTEP_QUANTUM, run_trial

POINT = ("right_ics2_mcl",)


def lockstep_speedup(
    subject: Path,
    model: Path,
    run_dir: Path,
    record: bool = True,
    quantum: int = LOCKSTEP_QUANTUM,
    lookahead: int = LOCKSTEP_LOOKAHEAD,
) -> dict:
    run = run_trial(
        run_dir, "bench-study-lockstep", subject=subject, model=model, vf="on",
        profile="expert", seed=1, points=POINT, record=record, quantum=quantum,
        lookahead=lookahead,
    )  # fmt: skip
    if run.result is None:
        raise RuntimeError(f"the lockstep trial failed ({run.error}); see {run_dir}")
    cpu = ", ".join(f"{n} {v:.0f}" for n, v in (run.cpu_pct or {}).items())
    what = f"quantum {quantum}, lookahead {lookahead}" + ("" if record else ", no recorder")
    print(f"  CPU % of one core over the exam ({what}): {cpu}")
    return {"sim_s": run.sim_s, "wall_s": run.wall_s, "sim_speedup": run.speedup}


def _gui_is_live(text: str) -> bool:
    """The GUI's panels show the follower (mode) and the ultrasound (a frame)."""
    return "mode: " in text and "ultrasound:" in text and "ultrasound: no frame" not in text


def live_with_gui(
    subject: Path, model: Path, run_dir: Path, seconds: float
) -> tuple[float, bool, int] | None:
    """The live follower's miss %, whether Chromium showed the GUI, and the cycles counted."""
    if importlib.util.find_spec("services.cli.gui") is None:
        return None
    from services.gui.headless_browser import available, gui_in_chromium

    no_browser = available()
    if no_browser is not None:
        print(f"  no browser on the GUI: {no_browser}")
    session = "bench-study-live"
    stack = SiteProcesses(run_dir, session)
    common, peer = ["--session", session], stack.peer_args
    mcap = run_dir / "live.mcap"
    with stack:
        stack.start(
            "follower", ["follower", *common, "--listen", stack.hub, "--skin", str(subject)]
        )
        stack.start("anatomy", ["anatomy", *common, *peer, "--model", str(model)])
        stack.start("ultrasound", ["us", *common, *peer, "--subject", str(subject)])
        stack.start("recorder", ["record", *common, *peer, "-o", str(mcap)])
        port = free_loopback_port()
        stack.start("gui", ["gui", *common, *peer, "--port", str(port)])
        if not stack.wait_alive(["follower", "anatomy", "ultrasound", "recorder"]):
            raise RuntimeError(f"a site did not come up; see {run_dir}")
        if stack.wait_fixtures(180.0) is None:
            raise RuntimeError(f"the follower did not build the fixtures; see {run_dir}")
        if stack.wait_log("gui", "gui: session", 60.0) is None:
            raise RuntimeError(f"the GUI did not start serving; see {run_dir / 'gui.log'}")
        leader = ["leader", *common, *peer, "--device", "virtual-operator", "--subject"]
        leader += [str(subject), "--exam", "--duration", str(seconds)]
        with ExitStack() as browser:
            if no_browser is None:
                try:
                    url = f"http://127.0.0.1:{port}/"
                    browser.enter_context(gui_in_chromium(url, _gui_is_live))
                    print("  the GUI is open in headless Chromium, its panels live")
                except Exception as exc:  # measured without the browser, and said so
                    no_browser = f"Chromium did not show the GUI ({type(exc).__name__}: {exc})"
                    print(f"  no browser on the GUI: {no_browser}")
            stack.start("leader", leader)
            stack.wait_exit("leader", seconds + 120.0)
            time.sleep(0.5)
        gui_alive = stack.procs["gui"].poll() is None
        stack.stop()
    if not gui_alive:
        print(f"  the GUI process ended early; see {run_dir / 'gui.log'}")
    cycles, miss_pct = loop_windows(mcap, session)["follower"]
    return miss_pct, no_browser is None, cycles


def run(seconds: float = 30.0, out: Path | None = None) -> dict:
    subject = default_patient(Path("runs"))
    model = fitted_model(subject)
    root = Path(out or tempfile.mkdtemp(prefix="pleura-bench-study-"))
    plain = lockstep_speedup(subject, model, root / "lockstep-plain", quantum=1, lookahead=1)
    print(f"  plain lockstep (turns every cycle): sim_speedup {plain['sim_speedup']:.3f}")
    lock = lockstep_speedup(subject, model, root / "lockstep")
    ratio = lock["sim_speedup"] / plain["sim_speedup"]
    print(
        f"  lockstep: one exam point, {lock['sim_s']:.1f} s simulated in {lock['wall_s']:.1f} s "
        f"wall: sim_speedup {lock['sim_speedup']:.3f} (target >= 2), {ratio:.2f}x the plain one"
    )
    bare = lockstep_speedup(subject, model, root / "lockstep-unrecorded", record=False)
    print(f"  lockstep without the recorder: sim_speedup {bare['sim_speedup']:.3f}")
    live = live_with_gui(subject, model, root / "live", seconds)
    miss, in_chromium, cycles = live if live is not None else (None, False, 0)
    if miss is None:
        print("  follower_miss_pct_with_gui: null (services/gui is not there)")
    else:
        where = "open in headless Chromium" if in_chromium else "running, no browser attached"
        print(
            f"  live exam ({seconds:.0f} s) with the GUI {where}: follower misses "
            f"{miss:.3f} % of {cycles} cycles while the leader ran (target <= 0.1)"
        )
    result = {
        "sim_speedup": lock["sim_speedup"],
        "follower_miss_pct_with_gui": miss,
        "gui_in_chromium": in_chromium,
        "live_cycles": cycles,
        "plain_sim_speedup": plain["sim_speedup"],
        "ratio_to_plain": ratio,
        "sim_speedup_unrecorded": bare["sim_speedup"],
        "quantum": LOCKSTEP_QUANTUM,
        "lookahead": LOCKSTEP_LOOKAHEAD,
    }
    print(json.dumps(result))
    return result
