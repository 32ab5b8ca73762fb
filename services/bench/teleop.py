"""`pleura bench teleop`: the full headless stack on this machine, each site its own process.

Follower (MuJoCo + fixtures of the fitted model, on the default patient's skin), anatomy
(serving the fitted model), ultrasound (25 Hz), recorder (everything) and the leader (the
virtual operator running the exam with the renderer) run for `seconds` after the set-up.
RTT is the leader's: command sent → follower state carrying that command's echo received at
the leader, so it includes the follower's cycle phase (up to one period) besides the two
network legs. cpu_pct is the CPU time of all site processes over the window, in percent of
one core (200 = both cores of a 2-core machine busy).
Before the stack starts, `machine_floor` measures the misses of a bare loop on this machine
(`floor_miss_pct`): what the sites' miss figures are to be read against.
Last line: JSON {rtt_us_p50, rtt_us_p99, leader_miss_pct, follower_miss_pct, cpu_pct,
floor_miss_pct}.
"""

from __future__ import annotations

import json
import re
import subprocess
import tempfile
import time
from pathlib import Path

import psutil

from services.bench.machine_floor import reference_loop_misses
from services.demo.default_patient import default_patient, fitted_model
from services.demo.stack import SiteProcesses

SESSION = "bench-teleop"
_LEADER = re.compile(
    r"leader: (\d+) cycles, ([\d.]+) % deadline misses, RTT p50 (\d+) µs p99 (\d+) µs"
)


def _cpu_seconds(procs: dict[str, subprocess.Popen]) -> dict[str, float]:
    """CPU seconds so far of each site process (with its worker children)."""
    out = {}
    for name, proc in procs.items():
        try:
            parent = psutil.Process(proc.pid)
            total = sum(sum(p.cpu_times()[:2]) for p in [parent, *parent.children(recursive=True)])
        except psutil.NoSuchProcess:
            continue
        out[name] = total
    return out


def loop_windows(mcap: Path, session: str) -> dict[str, tuple[int, float]]:
    """Cycles and miss % of each site's loop while the leader ran, from the 1 Hz statistics
    in the recording (the follower's set-up, before the leader started, is left out)."""
    import ormsgpack
    from mcap.records import Channel, Message

    from services.recorder.recovery import read_records

    topics: dict[int, str] = {}
    stats: dict[str, list[tuple[int, int, int]]] = {"leader": [], "follower": []}
    for record in read_records(mcap):
        if isinstance(record, Channel):
            topics[record.id] = record.topic
        elif isinstance(record, Message):
            topic = topics.get(record.channel_id, "")
            for site in stats:
                if topic == f"pleura/{session}/net/{site}/stats":
                    fields = ormsgpack.unpackb(record.data)
                    stats[site].append(
                        (record.log_time, fields["loop_cycles"], fields["loop_deadline_misses"])
                    )
    leader = stats["leader"]
    if len(leader) < 2:
        raise RuntimeError(f"{mcap}: too few leader statistics to bound the window")
    start, end = leader[0][0], leader[-1][0]
    out = {}
    for site, rows in stats.items():
        inside = [r for r in rows if start <= r[0] <= end]
        if len(inside) < 2:
            raise RuntimeError(f"{mcap}: too few {site} statistics in the window")
        cycles = inside[-1][1] - inside[0][1]
        misses = inside[-1][2] - inside[0][2]
        out[site] = (cycles, 100.0 * misses / max(cycles, 1))
    return out


def run(seconds: float = 60.0, out: Path | None = None) -> dict:
    subject = default_patient(Path("runs"))
    model = fitted_model(subject)
    floor = reference_loop_misses(min(20.0, seconds / 2))
    print(
        f"  machine floor: a bare 1 kHz SCHED_FIFO loop with 300 µs of work misses "
        f"{floor['miss_pct']:.3f} % (lateness max {floor['lateness_us_max'] / 1e3:.1f} ms)"
    )
    run_dir = Path(out or tempfile.mkdtemp(prefix="pleura-bench-teleop-"))
    stack = SiteProcesses(run_dir, SESSION)
    common = ["--session", SESSION]
    peer = stack.peer_args
    with stack:
        stack.start(
            "follower", ["follower", *common, "--listen", stack.hub, "--skin", str(subject)]
        )
        stack.start("anatomy", ["anatomy", *common, *peer, "--model", str(model)])
        stack.start("ultrasound", ["us", *common, *peer, "--subject", str(subject)])
        stack.start("recorder", ["record", *common, *peer, "-o", str(run_dir / "teleop.mcap")])
        if not stack.wait_alive(["follower", "anatomy", "ultrasound", "recorder"]):
            raise RuntimeError(f"a site did not come up; see {run_dir}")
        if stack.wait_fixtures(120.0) is None:
            raise RuntimeError(f"the follower did not build the fixtures; see {run_dir}")
        leader = ["leader", *common, *peer, "--device", "virtual-operator"]
        leader += ["--subject", str(subject), "--exam", "--duration", str(seconds)]
        stack.start("leader", leader)
        time.sleep(1.0)  # the leader's start-up (model query, loop start) is not measured
        cpu0, t0 = _cpu_seconds(stack.procs), time.monotonic()
        stack.wait_exit("leader", seconds - 2.0)  # measure while every site still runs
        cpu1, t1 = _cpu_seconds(stack.procs), time.monotonic()
        stack.wait_exit("leader", 60.0)
        time.sleep(0.3)
        stack.stop()
    leader_log = stack.log_path("leader").read_text(errors="replace")
    lm = _LEADER.search(leader_log)
    if lm is None:
        raise RuntimeError(f"no loop figures in the leader's log in {run_dir}")
    windows = loop_windows(run_dir / "teleop.mcap", SESSION)
    result = {
        "rtt_us_p50": float(lm.group(3)),
        "rtt_us_p99": float(lm.group(4)),
        "leader_miss_pct": windows["leader"][1],
        "follower_miss_pct": windows["follower"][1],
        "cpu_pct": 100.0 * (sum(cpu1.values()) - sum(cpu0.values())) / (t1 - t0),
        "floor_miss_pct": floor["miss_pct"],
    }
    per_site = {n: 100.0 * (cpu1[n] - cpu0.get(n, 0.0)) / (t1 - t0) for n in cpu1 if n in cpu0}
    print("  CPU % of one core: " + ", ".join(f"{n} {v:.0f}" for n, v in per_site.items()))
    print(
        f"  window {t1 - t0:.1f} s: leader {windows['leader'][0]} cycles, follower "
        f"{windows['follower'][0]} cycles (misses from their 1 Hz statistics in that window)"
    )
    print(f"  logs and recording in {run_dir}/")
    print(
        f"  RTT p50 {result['rtt_us_p50']:.0f} µs p99 {result['rtt_us_p99']:.0f} µs; misses "
        f"leader {result['leader_miss_pct']:.3f} % follower {result['follower_miss_pct']:.3f} %; "
        f"CPU {result['cpu_pct']:.0f} % of one core"
    )
    print(json.dumps(result))
    return result
