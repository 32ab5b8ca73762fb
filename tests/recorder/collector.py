"""A receiving process for timing tests: keeps (key, payload, receive time) of every sample.

Run as `python tests/recorder/collector.py PORT KEYEXPR OUT [RT_PRIORITY [COUNT]]`; it
listens on loopback PORT, prints "ready", and once it has COUNT samples (or on SIGTERM)
writes what it got to OUT (msgpack) and exits. With a priority it runs, its Zenoh threads
included, under SCHED_FIFO like a real-time site.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

import msgpack
import zenoh


def main(argv: list[str]) -> int:
    port, key, out = int(argv[0]), argv[1], argv[2]
    count = int(argv[4]) if len(argv) > 4 else None
    if len(argv) > 3 and int(argv[3]) > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(argv[3])))
        except (AttributeError, PermissionError, OSError) as exc:
            print(f"no SCHED_FIFO: {exc}", file=sys.stderr)
    got: list[tuple[str, bytes, int]] = []
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    config = zenoh.Config()
    config.insert_json5("listen/endpoints", f'["tcp/127.0.0.1:{port}"]')
    config.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(config) as session:
        def on_sample(sample: zenoh.Sample) -> None:
            now = time.monotonic_ns()
            got.append((str(sample.key_expr), sample.payload.to_bytes(), now))
            if count is not None and len(got) >= count:
                done.set()

        session.declare_subscriber(key, on_sample)
        print("ready", flush=True)
        while not done.wait(0.1):
            pass
    with open(out, "wb") as stream:
        msgpack.pack(got, stream)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
