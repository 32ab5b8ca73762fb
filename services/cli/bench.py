"""`pleura bench NAME`: benchmarks that print their figures and end with one JSON line."""

from __future__ import annotations

import argparse
import importlib
import inspect
import json

BENCHES = {
    "wire": "services.bench.wire",
    "record": "services.bench.record",
    "latency": "services.bench.latency",
    "follower": "services.bench.follower",
    "vf": "services.bench.vf",
    "fit": "services.bench.fit",
    "us": "services.bench.us",
    "teleop": "services.bench.teleop",
    "study": "services.bench.study",
}


SUMMARY_FIELDS = {
    "fit": [
        "fit_s_median",
        "baseline_fit_s_median",
        "speedup",
        "skin_err_mm_mean",
        "rib_err_mm_mean",
        "nd_err_cm_mean",
        "nrbb_err_cm_mean",
        "nlbb_err_cm_mean",
    ],
    "vf": [
        "step_us_p50",
        "step_us_p99",
        "triangles",
        "solver",
        "osqp_us_p99",
        "daqp_us_p99",
        "quadprog_us_p99",
        "active_set_us_p99",
        "step_us_p99_1m",
    ],
}
"""Benchmarks whose `run` returns the figures without printing the JSON line."""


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
    result = module.run(**kwargs)
    fields = SUMMARY_FIELDS.get(args.name)
    if fields is not None and isinstance(result, dict):
        # Benchmarks that only return their figures: print them, JSON last.
        for key, value in result.items():
            if key not in fields and not isinstance(value, (dict, list)):
                print(f"  {key}: {value}")
        print(json.dumps({key: result.get(key) for key in fields}, default=float))
    return 0
