"""`pleura bench latency`: requested vs measured one-way delay through two real Sites.

A sender process (the "leader" Site) publishes LeaderCommand at 1 kHz over loopback to a
receiving "follower" Site in this process. For each requested constant delay the rule is set
at run time through the control queryable (what `pleura net set` does) on the receiver's
inbound rule (`direction="in"`, the default) or on the sender's outbound rule
(`direction="out"`), then the one-way delay of every sample sent after the change is
measured as receive time (taken when the sample leaves the network model, before decoding)
minus the sender's send time, both CLOCK_MONOTONIC on one machine (never compare clocks of
two machines). The error includes the loopback transport itself (what 0 ms shows).
Last line: JSON with `max_abs_err_ms_p99`; target <= 0.5 ms.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import threading
import time
from typing import Any

import numpy as np

from schemas import LatencyRule, LeaderCommand
from services.site.network_control import set_network_rules
from services.site.rate_loop import FixedRateLoop
from services.site.site import Received, Site
from services.site.zenoh_config import TransportOptions, free_loopback_port

SESSION = "benchlatency"
TARGET_MS = 0.5
_GUARD_NS = 20_000_000
"""Samples sent in the first 20 ms after a change are not counted (rule just applied)."""



def _sender(port: int, rate_hz: float, ready: Any, done: Any, results: Any) -> None:
    options = TransportOptions(connect=[f"tcp/127.0.0.1:{port}"], listen=["tcp/127.0.0.1:0"])
    with Site("leader", SESSION, options, stats_period_s=0, rt_priority=20) as site:
        publisher = site.publisher(site.keys.leader_cmd, LeaderCommand)
        command = publisher.fields()
        command.update(position=(0.55, 0.01, 0.42), orientation=(1.0, 0.0, 0.0, 0.0))
        loop = FixedRateLoop(int(1e9 / rate_hz), site.clock)
        threading.Thread(target=lambda: (done.wait(), loop.stop()), daemon=True).start()
        ready.set()
        stats = loop.run(lambda k, deadline: publisher.send_fields(command.copy()))
        figures = stats.as_dict()
        figures["timer"] = _timer_figures(site)
        results.put(figures)


def _timer_figures(site: Site) -> dict[str, float]:
    """How late the site's delay line released (us): the timer's share of the error."""
    line = site.injector.scheduler
    if line is None or not hasattr(line, "lateness_us"):
        return {}
    p50, p99, p999 = line.lateness_us((50.0, 99.0, 99.9))
    return {
        "late_us_p50": round(p50, 1),
        "late_us_p99": round(p99, 1),
        "late_us_p999": round(p999, 1),
        "released": line.delivered,
        "realtime": bool(getattr(line, "realtime", False)),
    }


def _measure(
    samples: list[tuple[int, int, int]], start_ns: int, seconds: float, delay_ms: float
) -> np.ndarray:
    """(seq, send, recv) of the samples sent in [start, start + seconds)."""
    end = start_ns + int(seconds * 1e9)
    deadline = time.monotonic() + seconds + delay_ms / 1e3 + 3.0
    while time.monotonic() < deadline and not (samples and samples[-1][1] >= end):
        time.sleep(0.05)
    time.sleep(0.05)
    rows = [s for s in list(samples) if start_ns <= s[1] < end]
    return np.array(rows, dtype=np.int64).reshape(-1, 3)


def run(
    delays_ms: tuple[float, ...] = (0.0, 10.0, 50.0, 100.0, 250.0),
    rate_hz: float = 1000.0,
    seconds_per_delay: float = 3.0,
    direction: str = "in",
) -> dict[str, Any]:
    """Sweep the requested delays; print a table and a JSON last line; return the figures."""
    if direction not in ("in", "out"):
        raise ValueError("direction must be 'in' (receiver's inbound) or 'out' (sender's)")
    port = free_loopback_port()
    ctx = mp.get_context("spawn")  # Zenoh sessions must be opened after any fork
    ready, done, results = ctx.Event(), ctx.Event(), ctx.Queue()
    child = ctx.Process(target=_sender, args=(port, rate_hz, ready, done, results), daemon=True)
    samples: list[tuple[int, int, int]] = []

    def on_cmd(received: Received[LeaderCommand]) -> None:
        m = received.message
        samples.append((m.seq, m.send_time_ns, received.recv_ns))

    rows: list[dict[str, Any]] = []
    sender_loop: dict[str, Any] = {}
    receiver_timer: dict[str, float] = {}
    options = TransportOptions(listen=[f"tcp/127.0.0.1:{port}"])
    with Site("follower", SESSION, options, stats_period_s=0, rt_priority=20) as site:
        site.subscribe(site.keys.leader_cmd, LeaderCommand, on_cmd)
        target = "follower" if direction == "in" else "leader"
        child.start()
        try:
            deadline = time.monotonic() + 30
            while not ready.wait(0.1):
                if not child.is_alive() or time.monotonic() > deadline:
                    raise RuntimeError("bench latency: sender did not start")
            deadline = time.monotonic() + 10
            while len(samples) < 200 and time.monotonic() < deadline:
                time.sleep(0.05)
            if len(samples) < 200:
                raise RuntimeError("bench latency: no samples from the sender over loopback")
            for delay in delays_ms:
                rule = LatencyRule(
                    key_expr=site.keys.leader_cmd, direction=direction, delay_ms=delay
                )
                set_network_rules(site.session, SESSION, target, [rule], timeout_s=5.0)
                start = time.monotonic_ns() + _GUARD_NS
                cpu0, wall0 = time.process_time(), time.monotonic()
                data = _measure(samples, start, seconds_per_delay, delay)
                row = _row(delay, data)
                cpu = (time.process_time() - cpu0) / max(1e-9, time.monotonic() - wall0)
                row["receiver_cpu_pct"] = round(100.0 * cpu, 1)
                rows.append(row)
            receiver_timer = _timer_figures(site)
        finally:
            done.set()
            try:
                sender_loop = results.get(timeout=10)
            except Exception:
                sender_loop = {}
            child.join(timeout=10)
            if child.is_alive():
                child.terminate()
    worst = max((r["abs_err_ms_p99"] for r in rows), default=float("nan"))
    result = {
        "max_abs_err_ms_p99": round(worst, 4),
        "target_ms": TARGET_MS,
        "rate_hz": rate_hz,
        "direction": direction,
        "per_delay": rows,
        "sender_deadline_miss_pct": round(float(sender_loop.get("miss_pct", float("nan"))), 4),
        "delay_line": receiver_timer if direction == "in" else sender_loop.get("timer", {}),
    }
    _print_table(result)
    print(json.dumps(result))
    return result


def _row(delay_ms: float, data: np.ndarray) -> dict[str, Any]:
    if len(data) == 0:
        nan = float("nan")
        return {
            "requested_ms": delay_ms,
            "samples": 0,
            "lost": 0,
            "measured_ms_p50": nan,
            "measured_ms_p99": nan,
            "err_ms_p50": nan,
            "abs_err_ms_p99": nan,
            "abs_err_ms_max": nan,
        }
    measured = (data[:, 2] - data[:, 1]) / 1e6
    err = measured - delay_ms
    seqs = data[:, 0]
    expected = int(seqs.max() - seqs.min() + 1)
    return {
        "requested_ms": delay_ms,
        "samples": len(data),
        "lost": expected - len(np.unique(seqs)),
        "measured_ms_p50": round(float(np.percentile(measured, 50)), 4),
        "measured_ms_p99": round(float(np.percentile(measured, 99)), 4),
        "err_ms_p50": round(float(np.percentile(err, 50)), 4),
        "abs_err_ms_p99": round(float(np.percentile(np.abs(err), 99)), 4),
        "abs_err_ms_max": round(float(np.abs(err).max()), 4),
    }


def _print_table(result: dict[str, Any]) -> None:
    where = "receiver inbound" if result["direction"] == "in" else "sender outbound"
    print(f"latency: constant delay on the {where} rule, {result['rate_hz']:.0f} Hz, loopback")
    print(
        f"{'requested':>10} {'samples':>8} {'lost':>5} {'meas p50':>9} {'meas p99':>9} "
        f"{'err p50':>8} {'|err| p99':>9} {'|err| max':>9} {'rx cpu':>7}   (ms, %)"
    )
    for r in result["per_delay"]:
        print(
            f"{r['requested_ms']:>10.1f} {r['samples']:>8d} {r['lost']:>5d} "
            f"{r['measured_ms_p50']:>9.3f} {r['measured_ms_p99']:>9.3f} "
            f"{r['err_ms_p50']:>8.3f} {r['abs_err_ms_p99']:>9.3f} {r['abs_err_ms_max']:>9.3f}"
            f" {r.get('receiver_cpu_pct', float('nan')):>6.1f}%"
        )
    ok = result["max_abs_err_ms_p99"] <= TARGET_MS
    print(
        f"max |err| p99 {result['max_abs_err_ms_p99']:.3f} ms "
        f"(target <= {TARGET_MS} ms: {'met' if ok else 'NOT met'}); "
        f"sender deadline misses {result['sender_deadline_miss_pct']} %"
    )
    timer = result["delay_line"]
    if timer:
        print(
            f"delay line alone: late p50 {timer['late_us_p50']} us, p99 {timer['late_us_p99']}"
            f" us, p99.9 {timer['late_us_p999']} us over {timer['released']} releases"
            f" ({'SCHED_FIFO' if timer.get('realtime') else 'normal priority'})"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--delays", default="0,10,50,100,250", help="ms, comma-separated")
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--seconds", type=float, default=3.0, help="per delay")
    parser.add_argument("--direction", choices=["in", "out"], default="in")
    args = parser.parse_args(argv)
    delays = tuple(float(d) for d in args.delays.split(","))
    result = run(delays, args.rate, args.seconds, args.direction)
    return 0 if result["max_abs_err_ms_p99"] <= TARGET_MS else 1


if __name__ == "__main__":
    raise SystemExit(main())
