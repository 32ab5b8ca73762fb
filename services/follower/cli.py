"""`pleura follower`: the robot site."""

from __future__ import annotations

import argparse

from services.leader.cli import _add_network_arguments, make_injector
from services.site.site_options import (
    add_site_arguments,
    attach_clock,
    clock_from_args,
    transport_from_args,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("follower", help="run the follower (robot) site")
    add_site_arguments(parser, "follower")
    _add_network_arguments(parser)
    parser.add_argument("--rate", type=float, default=1000.0, help="loop rate (Hz)")
    parser.add_argument("--duration", type=float, default=None, help="seconds, then exit")
    parser.add_argument(
        "--lockstep-participants",
        default="leader",
        help="comma-separated sites the lockstep clock waits for (with --clock lockstep)",
    )
    parser.add_argument("--estop", action="store_true", help="start e-stopped (no motion)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from services.follower.site import EchoFollowerSite
    from services.site.process import on_stop_signal
    from services.site.site import Site

    participants = [p for p in args.lockstep_participants.split(",") if p]
    clock = clock_from_args(args, participants)
    site = Site(
        "follower",
        args.session,
        transport_from_args(args, "follower"),
        clock=clock,
        injector=make_injector(args),
        seed=args.seed,
        parameters={"rate_hz": args.rate, "robot": "echo (no physics)"},
    )
    with site:
        attach_clock(clock, site)
        follower = EchoFollowerSite(site, rate_hz=args.rate, rt_priority=args.rt_priority)
        follower.estopped = bool(args.estop)
        on_stop_signal(follower.stop)
        follower.run(args.duration)
        stats = follower.loop.statistics()
        print(f"follower: {stats.cycles} cycles, {stats.miss_pct:.3f} % deadline misses")
    return 0
