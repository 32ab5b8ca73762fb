"""`pleura bench NAME`: benchmarks that print their figures and end with one JSON line."""

from __future__ import annotations

import argparse
import importlib
import inspect

BENCHES = {
    "wire": "services.bench.wire",
    "record": "services.bench.record",
    "latency": "services.bench.latency",
    "follower": "services.bench.follower",
    "vf": "services.bench.vf",
    "fit": "services.bench.fit",
}


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("bench", help="run a benchmark (last line: JSON)")
    parser.add_argument("name", choices=sorted(BENCHES), help="which benchmark")
    parser.add_argument(
        "--seconds", type=float, default=None, help="duration where the benchmark has one"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    module = importlib.import_module(BENCHES[args.name])
    kwargs = {}
    if args.seconds is not None:
        params = inspect.signature(module.run).parameters
        for name in ("seconds", "duration_s", "seconds_per_delay"):
            if name in params:
                kwargs[name] = args.seconds
                break
    module.run(**kwargs)
    return 0
