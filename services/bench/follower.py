"""`pleura bench follower`: the follower cycle alone, then the live 1 kHz site.

1. One controller + simulation cycle (`FollowerCore.cycle` on the MuJoCo iiwa), p50/p99 µs,
   from `follower_cycle.measure_cycle`.
2. The real-time follower site for `seconds` (default 60) at 1 kHz on the wall clock, with a
   leader process on the same machine streaming over Zenoh a trajectory that presses the
   probe 5 mm into the default chest at several points. Reported: the cycle's compute time
   p50/p99 inside the live loop, the loop's deadline misses, the peak skin contact force
   (ground truth, per axis) and the largest 50 ms moving average of it (quasi-static).
"""

from __future__ import annotations

import json
import multiprocessing as mp
import time

import numpy as np

from services.bench.follower_cycle import measure_cycle, press_trajectory
from services.bench.machine_floor import reference_loop_misses
from services.exam.contact_force import impact_peak, quasi_static_peak
from services.follower.simulation.simulated_arm import build_simulated_arm
from services.follower.site.follower_site import FollowerSite
from services.leader.device import DeviceReading
from services.leader.site import LeaderSite
from services.site.site import Site
from services.site.zenoh_config import TransportOptions

SESSION = "benchfollower"


class PressingDevice:
    """Bench harness: the follower_cycle trajectory, from wherever the robot is aligned."""

    name = "pressing"

    def __init__(self) -> None:
        from services.follower.simulation.patient_surface import default_chest_surface

        self.skin = default_chest_surface()
        self.start: np.ndarray | None = None
        self.orientation = (1.0, 0.0, 0.0, 0.0)
        self.t0: int | None = None

    def align(self, position, orientation) -> None:
        self.start = np.asarray(position, dtype=float)
        self.orientation = tuple(orientation)
        self.t0 = None

    def read(self, t_ns: int) -> DeviceReading:
        if self.t0 is None:
            self.t0 = t_ns
        assert self.start is not None
        target = press_trajectory(self.skin, (t_ns - self.t0) * 1e-9, self.start)
        return DeviceReading(tuple(target.tolist()), self.orientation, engaged=True)

    def render(self, wrench, t_ns: int) -> None:
        return None

    def close(self) -> None:
        return None


def _leader(port: int, seconds: float, ready, done) -> None:
    options = TransportOptions(connect=[f"tcp/127.0.0.1:{port}"], listen=["tcp/127.0.0.1:0"])
    with Site("leader", SESSION, options, rt_priority=20) as site:
        leader = LeaderSite(site, PressingDevice(), rt_priority=20)
        ready.set()
        leader.run(seconds)
    done.set()


def run_live(seconds: float = 60.0, port: int = 17530) -> dict[str, float]:
    ctx = mp.get_context("spawn")
    ready, done = ctx.Event(), ctx.Event()
    arm = build_simulated_arm()
    options = TransportOptions(listen=[f"tcp/127.0.0.1:{port}"])
    cycle_ns: list[int] = []
    forces: list[np.ndarray] = []
    with Site("follower", SESSION, options, rt_priority=20) as site:
        follower = FollowerSite(site, arm, rt_priority=20)
        leader = ctx.Process(target=_leader, args=(port, seconds + 1.0, ready, done))
        leader.start()
        ready.wait(60)

        def cycle(k: int, deadline: int) -> None:
            t0 = time.perf_counter_ns()
            follower.cycle(k, deadline)
            cycle_ns.append(time.perf_counter_ns() - t0)
            forces.append(arm.robot.skin_contact_force())
            if done.is_set():
                follower.loop.stop()

        stats = follower.loop.run(cycle, max_cycles=int(seconds * 1000))
        mode = follower.core.gate.mode
        leader.join(10)
    cyc = np.asarray(cycle_ns[1000:] or cycle_ns, float) / 1e3  # after the first second
    quasi = quasi_static_peak(np.asarray(forces))
    return {
        "live_cycle_us_p50": float(np.percentile(cyc, 50)),
        "live_cycle_us_p99": float(np.percentile(cyc, 99)),
        "deadline_miss_pct": stats.miss_pct,
        "lateness_us_p99": stats.lateness_us_p99,
        "max_force_n": impact_peak(np.asarray(forces)),
        "max_force_quasistatic_n": quasi,
        "cycles": stats.cycles,
        "final_mode": mode,
    }


def run(seconds: float = 60.0) -> dict[str, float]:
    alone = measure_cycle(n=5000)
    print(
        f"follower cycle alone (FollowerCore + MuJoCo): p50 {alone['cycle_us_p50']:.0f} µs, "
        f"p99 {alone['cycle_us_p99']:.0f} µs (CPU p99 {alone['cycle_cpu_us_p99']:.0f} µs); "
        f"control+sim only p99 {alone['control_sim_us_p99']:.0f} µs"
    )
    floor = reference_loop_misses(min(20.0, seconds / 2))
    print(
        f"machine floor: a bare 1 kHz SCHED_FIFO loop with 300 µs of work misses "
        f"{floor['miss_pct']:.3f} % (lateness max {floor['lateness_us_max'] / 1e3:.1f} ms)"
    )
    live = run_live(seconds)
    print(
        f"live site {seconds:.0f} s at 1 kHz, leader pressing over Zenoh: cycle p50 "
        f"{live['live_cycle_us_p50']:.0f} µs p99 {live['live_cycle_us_p99']:.0f} µs, "
        f"deadline misses {live['deadline_miss_pct']:.3f} % (lateness p99 "
        f"{live['lateness_us_p99']:.0f} µs), max force {live['max_force_n']:.2f} N, "
        f"quasi-static {live['max_force_quasistatic_n']:.2f} N, mode {live['final_mode']}"
    )
    result = {
        "cycle_us_p50": round(alone["cycle_us_p50"], 1),
        "cycle_us_p99": round(alone["cycle_us_p99"], 1),
        "deadline_miss_pct": round(live["deadline_miss_pct"], 4),
        "max_force_n": round(live["max_force_n"], 3),
        "max_force_quasistatic_n": round(live["max_force_quasistatic_n"], 3),
        "live_cycle_us_p50": round(live["live_cycle_us_p50"], 1),
        "live_cycle_us_p99": round(live["live_cycle_us_p99"], 1),
        "floor_miss_pct": round(floor["miss_pct"], 4),
    }
    print(json.dumps(result))
    return result
