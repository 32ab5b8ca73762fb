"""The machine's own floor of deadline misses: a bare 1 kHz loop with a fixed Python load.

On a virtual machine the hypervisor now and then takes a vCPU away for a few milliseconds
(measured here: 2–8 ms, a few times a minute per vCPU, never both at once). A real-time loop
in the guest cannot see or avoid it, and every such stall is several missed cycles. This
loop, `FixedRateLoop` under the sites' SCHED_FIFO priority with `work_us` of arithmetic per
cycle and nothing else, shows how many misses the machine alone causes, so a site's figure
can be read against it.
"""

from __future__ import annotations

import multiprocessing as mp
import time

from services.site.rate_loop import FixedRateLoop
from services.site.site_options import SITE_RT_PRIORITY

RT_PRIORITY = SITE_RT_PRIORITY


def _burn(work_ns: int) -> None:
    end = time.perf_counter_ns() + work_ns
    while time.perf_counter_ns() < end:
        pass


def _reference_loop(seconds: float, work_us: float, out: mp.Queue) -> None:
    loop = FixedRateLoop(1_000_000, realtime_priority=RT_PRIORITY)
    work_ns = int(work_us * 1e3)
    stats = loop.run(lambda k, deadline: _burn(work_ns), max_cycles=int(seconds * 1000))
    out.put((stats.miss_pct, stats.lateness_us_p99, stats.lateness_us_max))


def reference_loop_misses(seconds: float = 10.0, work_us: float = 300.0) -> dict[str, float]:
    """Misses (%) and lateness p99/max (µs) of the bare loop, in a process of its own (the
    caller's scheduling class stays as it is)."""
    ctx = mp.get_context("spawn")
    out: mp.Queue = ctx.Queue()
    child = ctx.Process(target=_reference_loop, args=(seconds, work_us, out), daemon=True)
    child.start()
    miss_pct, late_p99, late_max = out.get(timeout=seconds + 60.0)
    child.join(timeout=10.0)
    return {"miss_pct": miss_pct, "lateness_us_p99": late_p99, "lateness_us_max": late_max}
