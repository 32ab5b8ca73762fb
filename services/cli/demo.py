"""`pleura demo`: a whole simulated 4-point LUS exam, every site its own process on loopback."""

from __future__ import annotations

import argparse
from dataclasses import fields
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("demo", help="run a simulated exam on loopback, then report")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="stop the exam after this many seconds (default: when every point is done)",
    )
    parser.add_argument("--points", default="all", help="all, a count, or names (R2,R4,L2,L4)")
    parser.add_argument("--session", default="demo")
    parser.add_argument("--out", type=Path, default=Path("runs"), help="where runs are written")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--delay", default=None, help="inject a delay on the follower, e.g. 50ms")
    parser.add_argument("--headless", action="store_true", help="no web GUI and no camera views")
    parser.add_argument("--gui-port", type=int, default=8080, help="the web GUI's HTTP port")
    parser.add_argument("--vf", choices=["on", "off"], default="on", help="virtual fixtures")
    parser.add_argument(
        "--profile", default="expert", help="virtual operator profile (naive, expert, or JSON)"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from services.demo.exam_demo import DemoConfig, run_demo

    return run_demo(DemoConfig(**{f.name: getattr(args, f.name) for f in fields(DemoConfig)}))
