"""`pleura bench record`: how much a recorder keeps of 5 key expressions at 1 kHz each.

Two processes over real Zenoh on loopback, as in a lab: a publisher (this module run with
`--publish`) sends `keys` LeaderCommand streams at `rate_hz` on a drift-free loop; a
`pleura record` process writes them to MCAP. Afterwards the file is counted: lost = sent -
written (whatever the cause: Zenoh drops under congestion, a full recorder queue, a crash).
Prints the figures, then one JSON line {"sent", "written", "lost", "queue_max", "mb_per_min"}.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from services.site.zenoh_config import free_loopback_port

ROOT = Path(__file__).resolve().parents[2]
KEY_PREFIX = "pleura/bench/stream"



def _python(*args: str) -> list[str]:
    return [sys.executable, *args]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _wait_line(proc: subprocess.Popen[str], text: str, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            raise RuntimeError(f"process ended before printing {text!r}")
        if text in line:
            return line
    raise RuntimeError(f"no {text!r} within {timeout_s} s")


def run(
    duration_s: float = 60.0,
    keys: int = 5,
    rate_hz: int = 1000,
    rt_priority: int | None = 20,
    congestion: str = "drop",
) -> dict[str, Any]:
    """`rt_priority`: both processes under SCHED_FIFO (as `--rt-priority` sites run);
    `congestion`: "drop" is the live control-stream QoS, "block" takes Zenoh's own drops
    out of the count, leaving what the recorder loses."""
    if congestion not in ("drop", "block"):
        raise ValueError("congestion must be drop or block")
    port = free_loopback_port()
    rt = [] if rt_priority is None else ["--rt-priority", str(rt_priority)]
    with tempfile.TemporaryDirectory(prefix="pleura-bench-record-") as tmp:
        path = Path(tmp) / "bench.mcap"
        publisher = subprocess.Popen(
            _python(
                "-m",
                "services.bench.record",
                "--publish",
                "--port",
                str(port),
                "--duration",
                str(duration_s),
                "--keys",
                str(keys),
                "--rate",
                str(rate_hz),
                "--congestion",
                congestion,
                *rt,
            ),
            cwd=ROOT,
            env=_env(),
            stdout=subprocess.PIPE,
            text=True,
        )
        recorder = None
        try:
            _wait_line(publisher, "listening", 30)
            recorder = subprocess.Popen(
                _python(
                    "-m",
                    "services.cli",
                    "record",
                    "-o",
                    str(path),
                    "--keys",
                    f"{KEY_PREFIX}/**",
                    "--connect",
                    f"tcp/127.0.0.1:{port}",
                    "--listen",
                    "tcp/127.0.0.1:0",
                    *rt,
                ),
                cwd=ROOT,
                env=_env(),
                stdout=subprocess.PIPE,
                text=True,
            )
            _wait_line(recorder, "(ready)", 30)
            out, _ = publisher.communicate(timeout=duration_s + 60)
            sent_info = json.loads(out.strip().splitlines()[-1])
            recorder.send_signal(signal.SIGINT)
            rec_out, _ = recorder.communicate(timeout=120)
            rec_summary = json.loads(rec_out.strip().splitlines()[-1])
            written = _count(path)
            size = path.stat().st_size
        finally:
            for proc in (publisher, recorder):
                if proc is not None and proc.poll() is None:
                    proc.kill()
                    proc.wait()
    sent = int(sent_info["sent"])
    result = {
        "sent": sent,
        "written": written,
        "lost": sent - written,
        "queue_max": int(rec_summary["queue_max"]),
        "mb_per_min": round(size / 1e6 / (duration_s / 60.0), 3),
    }
    mode = "normal scheduling" if rt_priority is None else f"SCHED_FIFO {rt_priority}"
    mode += f", congestion {congestion}"
    print(
        f"publisher ({mode}): {keys} keys x {rate_hz} Hz for {duration_s:.0f} s, sent {sent}, "
        f"loop deadline misses {sent_info['loop_miss_pct']:.3f} %"
    )
    print(
        f"recorder: received {rec_summary['received']}, written {written}, "
        f"queue dropped {rec_summary['dropped']}, "
        f"queue max {rec_summary['queue_max']} of {rec_summary['queue_size']}, "
        f"{rec_summary['chunks']} chunks, file {size / 1e6:.2f} MB"
    )
    print(json.dumps(result), flush=True)
    return result


def _count(path: Path) -> int:
    from mcap.reader import make_reader

    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    if summary is None or summary.statistics is None:
        raise RuntimeError(f"{path} is not a finished recording")
    return sum(
        n
        for cid, n in summary.statistics.channel_message_counts.items()
        if summary.channels[cid].topic.startswith(KEY_PREFIX)
    )


def publish(
    port: int,
    duration_s: float,
    keys: int,
    rate_hz: int,
    rt_priority: int | None = None,
    congestion: str = "drop",
) -> None:
    """The publisher process: `keys` LeaderCommand streams at `rate_hz` each."""
    import zenoh

    from schemas import LeaderCommand, encode, encoding_for
    from services.site.qos import StreamKind, publisher_qos
    from services.site.rate_loop import FixedRateLoop, make_thread_realtime
    from services.site.site import new_epoch
    from services.site.zenoh_config import TransportOptions, open_session

    if rt_priority is not None:  # before the session: Zenoh's threads inherit it
        make_thread_realtime(rt_priority)
    options = TransportOptions(mode="peer", listen=[f"tcp/127.0.0.1:{port}"])
    epoch = new_epoch()
    qos = publisher_qos(StreamKind.CONTROL)
    if congestion == "block":
        qos["congestion_control"] = zenoh.CongestionControl.BLOCK
    encoding = zenoh.Encoding(encoding_for(LeaderCommand))
    with open_session(options) as session:
        pubs = [
            session.declare_publisher(f"{KEY_PREFIX}/{i}", encoding=encoding, **qos)
            for i in range(keys)
        ]
        print("listening", flush=True)
        deadline = time.monotonic() + 30
        while not all(p.matching_status for p in pubs) and time.monotonic() < deadline:
            time.sleep(0.01)
        # Peers that just met may still be meshing (gossip opens and drops links): samples
        # sent in that first moment can vanish before any recorder could see them.
        time.sleep(1.0)
        cycles = int(duration_s * rate_hz)
        loop = FixedRateLoop(int(1e9 / rate_hz))
        sent = 0

        def body(cycle: int, deadline_ns: int) -> None:
            nonlocal sent
            t = cycle / rate_hz
            for i, pub in enumerate(pubs):
                message = LeaderCommand(
                    epoch=epoch,
                    seq=cycle + 1,
                    send_time_ns=time.monotonic_ns(),
                    position=(0.1 * math.sin(t + i), 0.05 * math.sin(2 * t), 0.3),
                    orientation=(1.0, 0.0, 0.0, 0.0),
                    engaged=True,
                )
                pub.put(encode(message))
                sent += 1

        stats = loop.run(body, max_cycles=cycles)
        time.sleep(1.0)  # let the last samples reach the recorder
    print(json.dumps({"sent": sent, "loop_miss_pct": stats.miss_pct}), flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--publish", action="store_true", help="run the publisher process")
    parser.add_argument("--port", type=int, default=0)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--keys", type=int, default=5)
    parser.add_argument("--rate", type=int, default=1000)
    parser.add_argument("--rt-priority", type=int, default=None)
    parser.add_argument("--congestion", choices=["drop", "block"], default="drop")
    args = parser.parse_args(argv)
    if args.publish:
        publish(args.port, args.duration, args.keys, args.rate, args.rt_priority, args.congestion)
    else:
        run(args.duration, args.keys, args.rate, args.rt_priority, args.congestion)
    return 0


if __name__ == "__main__":
    sys.exit(main())
