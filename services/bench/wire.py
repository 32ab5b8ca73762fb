"""`pleura bench wire`: what pleura's transport adds to a raw Zenoh round trip.

Two processes ping-pong at 1 kHz. Even cycles send a raw eclipse-zenoh ping (bytes of the
same size as the encoded LeaderCommand, echoed as bytes of the size of an encoded
FollowerState); odd cycles send a LeaderCommand through pleura's `Site` (validate, encode,
network layer at zero delay, decode, sequence check) answered from the receive callback with
a FollowerState. Both use identical QoS. Times are taken in the receive callback. The added
latency is the difference of the two distributions' percentiles in the same run. pleura's
messages carry every field, as the leader and follower sites send them (`send_fields`).

Both processes read one monotonic clock (same machine), so each round trip also splits into
one-way legs: forward (ping sent to echo arrival), echo (arrival to pong sent) and back (pong
sent to its arrival). The bookkeeping for them happens after each put or arrival stamp.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import time

import numpy as np
import zenoh

from schemas import FollowerState, LeaderCommand, encode
from services.site.qos import StreamKind, publisher_qos
from services.site.rate_loop import FixedRateLoop
from services.site.site import Received, Site
from services.site.site_options import SITE_RT_PRIORITY
from services.site.zenoh_config import TransportOptions

SESSION = "benchwire"
RAW_PING = "bench/raw/ping"
RAW_PONG = "bench/raw/pong"
IDENTITY = (1.0, 0.0, 0.0, 0.0)
RT_PRIORITY = SITE_RT_PRIORITY
"""As `pleura leader` and `pleura follower` run by default (where the system allows it)."""


def _command_fields() -> dict[str, object]:
    """Every field, as `pleura leader` sends them."""
    return {
        "position": (0.55, 0.01, 0.42),
        "orientation": IDENTITY,
        "engaged": True,
        "buttons": 0,
        "echo_epoch": 2**40,
        "echo_seq": 1000,
        "echo_send_time_ns": 10**12,
        "echo_age_ns": 120_000,
        "sim_time_ns": None,
        "gripper": 0.0,
    }


def _state_fields(cmd: LeaderCommand) -> dict[str, object]:
    q = [0.1, -0.2, 0.3, -1.2, 0.05, 0.9, 0.0]
    return {
        "echo_epoch": cmd.epoch,
        "echo_seq": cmd.seq,
        "echo_send_time_ns": cmd.send_time_ns,
        "echo_age_ns": 0,
        "q": q,
        "dq": q,
        "tau": q,
        "tcp_position": cmd.position,
        "tcp_orientation": cmd.orientation,
        "wrench": (0.1, 0.2, 3.0, 0.0, 0.0, 0.0),
        "reference_position": cmd.position,
        "reference_orientation": cmd.orientation,
        "constrained_position": cmd.position,
        "constrained_orientation": cmd.orientation,
        "mode": "engaged",
        "link_quality": "excellent",
        "sim_time_ns": None,
    }


def payload_sizes() -> tuple[int, int]:
    cmd = LeaderCommand(epoch=2**62, seq=10**6, send_time_ns=10**15, **_command_fields())
    state = FollowerState(epoch=2**62, seq=10**6, send_time_ns=10**15, **_state_fields(cmd))
    return len(encode(cmd)), len(encode(state))


Echoes = dict[int, tuple[int, int]]
"""Per ping (raw: its cycle; pleura: the command's seq): arrival and pong sent, in ns."""


def one_way_legs(
    sent: dict[int, int], echoes: Echoes, arrived: dict[int, int]
) -> tuple[float, float, float] | None:
    """Medians (µs) of forward, echo and back legs of the round trips seen whole, from the
    ping's send time, the echo's arrival and pong-sent times and the pong's arrival."""
    whole = [k for k in sent if k in echoes and k in arrived]
    if not whole:
        return None
    times = np.array([(sent[k], *echoes[k], arrived[k]) for k in whole], dtype=np.int64)
    forward, echo, back = np.median(np.diff(times, axis=1), axis=0) / 1e3
    return float(forward), float(echo), float(back)


def _ponger(port: int, ready: mp.Event, done: mp.Event, echoes: mp.Queue) -> None:
    """The echoing side; reports each echo's arrival and pong-sent times."""
    _, pong_size = payload_sizes()
    raw_echoes: Echoes = {}
    pleura_echoes: Echoes = {}
    options = TransportOptions(listen=[f"tcp/127.0.0.1:{port}"])
    with Site("follower", SESSION, options, stats_period_s=0, rt_priority=RT_PRIORITY) as site:
        raw_pub = site.session.declare_publisher(RAW_PONG, **publisher_qos(StreamKind.CONTROL))
        pad = bytes(pong_size - 8)

        def on_raw(sample: zenoh.Sample) -> None:
            arrival = time.monotonic_ns()
            ping = sample.payload.to_bytes()
            raw_pub.put(ping[:8] + pad)
            raw_echoes[int.from_bytes(ping[:8], "little", signed=True)] = (
                arrival,
                time.monotonic_ns(),
            )

        site.session.declare_subscriber(RAW_PING, on_raw)
        state_pub = site.publisher(site.keys.follower_state, FollowerState, StreamKind.CONTROL)

        # The application's part (the robot state) is the same every time; the echo of the
        # command is what changes. Only the transport's work is timed beside raw Zenoh.
        # The map is filled once and copied per echo, as `Publisher.fields` allows.
        template = state_pub.fields()
        template.update(
            _state_fields(LeaderCommand(epoch=1, seq=1, send_time_ns=1, **_command_fields()))
        )

        def on_cmd(received: Received[LeaderCommand]) -> None:
            cmd = received.message
            fields = template.copy()
            fields["echo_epoch"] = cmd.epoch
            fields["echo_seq"] = cmd.seq
            fields["echo_send_time_ns"] = cmd.send_time_ns
            state_pub.send_fields(fields)
            pleura_echoes[cmd.seq] = (received.recv_ns, time.monotonic_ns())

        site.subscribe(site.keys.leader_cmd, LeaderCommand, on_cmd)
        ready.set()
        done.wait()
    echoes.put((raw_echoes, pleura_echoes))


def _p50(spans_ns: list[int]) -> str:
    return f"{np.percentile(spans_ns, 50) / 1e3:.1f}" if spans_ns else "?"


def _legs(raw: tuple[float, float, float] | None, pleura: tuple[float, float, float] | None) -> str:
    if raw is None or pleura is None:
        return "?"
    names = ("forward", "echo", "back")
    return ", ".join(f"{n} {r:.1f} / {p:.1f}" for n, r, p in zip(names, raw, pleura, strict=True))


def run(seconds: float = 30.0, rate_hz: float = 1000.0, port: int = 17490) -> dict[str, float]:
    ctx = mp.get_context("spawn")  # Zenoh sessions must be opened after any fork
    ready, done, echoes = ctx.Event(), ctx.Event(), ctx.Queue()
    child = ctx.Process(target=_ponger, args=(port, ready, done, echoes), daemon=True)
    child.start()
    if not ready.wait(30):
        raise RuntimeError("bench wire: ponger did not start")
    ping_size, _ = payload_sizes()
    cycles = int(seconds * rate_hz)
    # Send and arrival times (ns) by ping: the round trips and their legs.
    raw_sent: dict[int, int] = {}
    raw_arrived: dict[int, int] = {}
    pleura_sent: dict[int, int] = {}
    """The stamps of the commands whose state came back (echoed in it), by seq."""
    pleura_arrived: dict[int, int] = {}
    pleura_pings = 0
    raw_send_span: list[int] = []
    pleura_send_span: list[int] = []
    options = TransportOptions(connect=[f"tcp/127.0.0.1:{port}"], listen=["tcp/127.0.0.1:0"])
    try:
        with Site("leader", SESSION, options, stats_period_s=0, rt_priority=RT_PRIORITY) as site:
            raw_pub = site.session.declare_publisher(RAW_PING, **publisher_qos(StreamKind.CONTROL))

            def on_raw(sample: zenoh.Sample) -> None:
                now = time.monotonic_ns()
                seq = int.from_bytes(sample.payload.to_bytes()[:8], "little", signed=True)
                if seq in raw_sent and seq not in raw_arrived:
                    raw_arrived[seq] = now

            def on_state(received: Received[FollowerState]) -> None:
                state = received.message
                pleura_sent[state.echo_seq] = state.echo_send_time_ns
                pleura_arrived[state.echo_seq] = received.recv_ns

            site.session.declare_subscriber(RAW_PONG, on_raw)
            site.subscribe(site.keys.follower_state, FollowerState, on_state)
            cmd_pub = site.publisher(site.keys.leader_cmd, LeaderCommand, StreamKind.CONTROL)
            pad = bytes(ping_size - 8)
            command = cmd_pub.fields()
            command.update(_command_fields())
            # Warm up until both kinds of pong come back, then measure from a clean slate.
            deadline = time.monotonic() + 20.0
            k = -1
            while (not raw_arrived or not pleura_arrived) and time.monotonic() < deadline:
                raw_sent[k] = time.monotonic_ns()
                raw_pub.put(k.to_bytes(8, "little", signed=True) + pad)
                cmd_pub.send_fields(command.copy())
                k -= 1
                time.sleep(0.01)
            time.sleep(0.2)
            for warmed_up in (raw_sent, raw_arrived, pleura_sent, pleura_arrived):
                warmed_up.clear()

            def cycle(k: int, deadline_ns: int) -> None:
                nonlocal pleura_pings
                if k % 2 == 0:
                    raw_sent[k] = start = time.monotonic_ns()
                    raw_pub.put(k.to_bytes(8, "little", signed=True) + pad)
                    raw_send_span.append(time.monotonic_ns() - start)
                else:
                    start = time.monotonic_ns()
                    cmd_pub.send_fields(command.copy())
                    pleura_send_span.append(time.monotonic_ns() - start)
                    pleura_pings += 1

            loop = FixedRateLoop(int(1e9 / rate_hz), site.clock)
            stats = loop.run(cycle, max_cycles=cycles)
            time.sleep(0.5)  # last pongs
    finally:
        done.set()
        try:
            raw_echoes, pleura_echoes = echoes.get(timeout=10)
        except Exception:  # the ponger died: its echoes are unknown, the RTTs still stand
            raw_echoes, pleura_echoes = {}, {}
        child.join(timeout=10)
    raw = np.array([t - raw_sent[k] for k, t in raw_arrived.items()]) / 1e3  # µs
    ple = np.array([t - pleura_sent[k] for k, t in pleura_arrived.items()]) / 1e3
    raw_p50, raw_p99 = np.percentile(raw, [50, 99]) if raw.size else (np.nan, np.nan)
    ple_p50, ple_p99 = np.percentile(ple, [50, 99]) if ple.size else (np.nan, np.nan)
    raw_expected = (cycles + 1) // 2
    lost = (raw_expected - raw.size) + (pleura_pings - ple.size)
    result = {
        "raw_rtt_us_p50": round(float(raw_p50), 1),
        "raw_rtt_us_p99": round(float(raw_p99), 1),
        "pleura_rtt_us_p50": round(float(ple_p50), 1),
        "pleura_rtt_us_p99": round(float(ple_p99), 1),
        "added_us_p50": round(float(ple_p50 - raw_p50), 1),
        "added_us_p99": round(float(ple_p99 - raw_p99), 1),
        "lost": int(lost),
        "deadline_miss_pct": round(stats.miss_pct, 4),
    }
    legs = _legs(
        one_way_legs(raw_sent, raw_echoes, raw_arrived),
        one_way_legs(pleura_sent, pleura_echoes, pleura_arrived),
    )
    print(
        f"wire: {cycles} cycles at {rate_hz:.0f} Hz, payloads {payload_sizes()} B\n"
        f"  raw    RTT p50 {raw_p50:7.1f} µs  p99 {raw_p99:7.1f} µs  ({raw.size} pongs)\n"
        f"  pleura RTT p50 {ple_p50:7.1f} µs  p99 {ple_p99:7.1f} µs  ({ple.size} pongs)\n"
        f"  added       p50 {result['added_us_p50']:7.1f} µs"
        f"  p99 {result['added_us_p99']:7.1f} µs\n"
        f"  loop lateness p99 {stats.lateness_us_p99:.0f} µs, misses {stats.miss_pct:.3f} %\n"
        f"  where the time goes (p50, µs; raw / pleura): "
        f"ping send {_p50(raw_send_span)} / {_p50(pleura_send_span)}, "
        f"echo (arrival to pong sent) {_p50([b - a for a, b in raw_echoes.values()])} / "
        f"{_p50([b - a for a, b in pleura_echoes.values()])}\n"
        f"  one-way legs (p50, µs; raw / pleura): {legs}"
    )
    print(json.dumps(result))
    return result
