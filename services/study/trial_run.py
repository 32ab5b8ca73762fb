"""One trial: the whole stack on the lockstep clock, as processes on a loopback hub.

The follower drives the clock and waits for the leader and the ultrasound each tick; it
ticks first once both say ready, which each does only when its loop waits for its first
deadline. The ultrasound starts with the follower, so its start-up overlaps the building of
the fixtures; the fixtures of the served model are built before the first tick, so both
conditions start from the same simulated instant. The trial's wall time runs from the
first tick to the leader's exit.
"""

from __future__ import annotations

import json
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path

import psutil

from services.demo.stack import SiteProcesses
from services.site.lockstep import FIRST_TICK
from services.site.site_options import SITE_RT_PRIORITY

LOCKSTEP_QUANTUM = 5
"""Cycles the follower runs per lockstep hand-off in a trial (see services/site/lockstep.py)."""
LOCKSTEP_LOOKAHEAD = 10
"""Cycles (ms of simulated time) a leader's command takes to apply in a trial: two quanta,
so the follower runs one quantum while the leader runs the previous one."""
LOCKSTEP_RT_PRIORITY = SITE_RT_PRIORITY
"""SCHED_FIFO priority of a trial's follower, leader and ultrasound (0: ordinary scheduling).
A hand-off wakes a thread in another process several times a quantum; under SCHED_FIFO it
runs at once instead of queueing behind the recorder (docs/lockstep.md)."""


def trial_rt_priority(jobs: int, cpus: int | None = None) -> int:
    """SCHED_FIFO only while each trial has two cores to itself: a trial's real-time sites
    keep about 1.3 cores busy, and trials sharing cores would leave ordinary processes
    (the recorders among them) next to nothing."""
    cpus = cpus or os.cpu_count() or 1
    return LOCKSTEP_RT_PRIORITY if 2 * max(1, jobs) <= cpus else 0


_RESULT = re.compile(r"^exam result: (\{.*\})\s*$", re.M)
_CYCLES = re.compile(r"leader: (\d+) cycles")


@dataclass
class TrialRun:
    result: dict | None
    sim_s: float
    wall_s: float
    error: str | None = None
    cpu_pct: dict[str, float] | None = None
    """Per site, CPU time over the exam in percent of one core (with worker children)."""

    @property
    def speedup(self) -> float | None:
        return self.sim_s / self.wall_s if self.wall_s > 0 and self.sim_s > 0 else None


def run_trial(
    run_dir: Path,
    session: str,
    *,
    subject: Path,
    model: Path,
    vf: str,
    profile: str,
    seed: int,
    points: tuple[str, ...],
    delay: str | None = None,
    budget_s: float = 120.0,
    record: bool = True,
    quantum: int = LOCKSTEP_QUANTUM,
    lookahead: int | None = LOCKSTEP_LOOKAHEAD,
    extra_sites: dict[str, list[str]] | None = None,
    rt_priority: int | None = None,
) -> TrialRun:
    """Run one lockstep exam and return its ExamResult (as a dict), simulated and wall
    seconds of the exam. Logs and the MCAP go to `run_dir`. `rt_priority`: the sites'
    SCHED_FIFO priority (default: `trial_rt_priority` of one trial on this machine)."""
    if rt_priority is None:
        rt_priority = trial_rt_priority(1)
    stack = SiteProcesses(run_dir, session)
    # The sites under SCHED_FIFO (`rt_priority`), the recorder not: it keeps up in the rest
    # of the machine, and on the lockstep clock a busy receiver makes publishers block (no
    # sample is ever dropped), never lose data. The clock's waits sleep (on conditions, or
    # in 0.1-0.2 ms naps while a hand-off's samples land): nothing spins at that priority.
    lock = ["--session", session, "--seed", str(seed), "--clock", "lockstep"]
    lock += ["--rt-priority", str(rt_priority)]
    peer = stack.peer_args
    follower = ["-v", "follower", *lock, "--listen", stack.hub, "--skin", str(subject)]
    follower += ["--vf", vf, "--lockstep-participants", "leader,ultrasound"]
    follower += ["--lockstep-quantum", str(quantum)]
    if lookahead is not None:
        follower += ["--lockstep-lookahead", str(lookahead)]
    if delay:
        follower += ["--delay", delay]
    leader = ["-v", "leader", *lock, *peer, "--device", "virtual-operator", "--profile", profile]
    leader += ["--subject", str(subject), "--exam", "--points", ",".join(points), "--vf", vf]
    leader += ["--budget", str(budget_s)]
    error, wall_s = None, 0.0
    with stack:
        stack.start("follower", follower)
        stack.start("anatomy", ["anatomy", "--session", session, *peer, "--model", str(model)])
        sites = ["follower", "anatomy"]
        if record:
            mcap = str(run_dir / "trial.mcap")
            record_args = ["record", "--session", session, "--rt-priority", "0", *peer]
            stack.start("recorder", [*record_args, "-o", mcap])
            sites.append("recorder")
        ultrasound = ["-v", "us", *lock, *peer, "--nice", "0", "--subject", str(subject)]
        stack.start("ultrasound", ultrasound)
        sites.append("ultrasound")
        for name, argv in (extra_sites or {}).items():
            stack.start(name, argv)
        if not stack.wait_alive(sites, 180.0):
            error = "a site did not come up"
        elif stack.wait_log("follower", "fixtures of model", 300.0) is None:
            error = "the follower did not build the served model's fixtures"
        else:
            stack.start("leader", leader)
            if not stack.wait_alive(["leader"], 120.0):
                error = "the leader did not come up"
        cpu_pct = None
        if error is None and (t0 := first_tick(stack)) is None:
            error = "the follower did not start the clock"
        if error is None:
            t_cpu, cpu0 = time.monotonic(), _cpu_seconds(stack)
            limit = 600.0 + 8.0 * budget_s * len(points)  # 1/8 real time at worst
            code, cpu1, stalled = None, dict(cpu0), None
            while code is None and time.monotonic() - t0 < limit and stalled is None:
                cpu1.update(_cpu_seconds(stack))  # the leader's last figures before it exits
                code = stack.wait_exit("leader", 1.0)
                stalled = lockstep_stall(stack.log_path("follower"))
            wall_s = time.monotonic() - t0
            cpu1.update(_cpu_seconds(stack))
            cpu_wall = time.monotonic() - t_cpu
            cpu_pct = {n: 100.0 * (cpu1[n] - cpu0[n]) / cpu_wall for n in cpu1 if n in cpu0}
            if stalled is not None:
                error = f"lockstep stalled at t = {stalled / 1e9:.3f} s (a lost tick or ack)"
            elif code is None:
                error = f"the exam did not end within {limit:.0f} s"
            elif code != 0:
                error = f"the leader exited with {code}"
        time.sleep(0.3)  # the recorder's last samples
        stack.stop()
    path = stack.log_path("leader")
    log = path.read_text(errors="replace") if path.exists() else ""
    found = _RESULT.search(log)
    cycles = _CYCLES.search(log)
    result = json.loads(found.group(1)) if found else None
    if result is None and error is None:
        error = "no exam result in the leader's log"
    sim_s = int(cycles.group(1)) / 1000.0 if cycles else 0.0
    if result is not None:
        (run_dir / "exam_result.json").write_text(json.dumps(result, indent=2))
    return TrialRun(result=result, sim_s=sim_s, wall_s=wall_s, error=error, cpu_pct=cpu_pct)


_WAITING = re.compile(r"lockstep waiting for \[[^\]]*\] at t=(\d+) ns")


def lockstep_stall(follower_log: Path, warnings: int = 8) -> int | None:
    """The simulated time the driver has been stuck at for `warnings` of its 5 s warnings
    (40 s by default), past t = 0 (start-up waits are not stalls); else None.

    The clock's ticks and acks go with the control streams' DROP congestion control, so a
    sample dropped under CPU starvation is never re-sent and the run cannot go on."""
    try:
        text = follower_log.read_text(errors="replace")[-20_000:]
    except FileNotFoundError:
        return None
    times = _WAITING.findall(text)
    if len(times) < warnings or times[-1] == "0":
        return None
    return int(times[-1]) if len(set(times[-warnings:])) == 1 else None


def _cpu_seconds(stack: SiteProcesses) -> dict[str, float]:
    out = {}
    for name, proc in stack.procs.items():
        try:
            parent = psutil.Process(proc.pid)
            family = [parent, *parent.children(recursive=True)]
            out[name] = sum(sum(p.cpu_times()[:2]) for p in family)
        except psutil.NoSuchProcess:
            continue
    return out


def first_tick(stack: SiteProcesses, timeout_s: float = 180.0) -> float | None:
    """The monotonic time (s, system-wide) of the driver's first tick, from its log."""
    line = stack.wait_log("follower", FIRST_TICK, timeout_s)
    found = re.search(r"monotonic ([0-9.]+) s", line or "")
    return float(found.group(1)) if found else None
