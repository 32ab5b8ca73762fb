"""`pleura leader`: the haptic site."""

from __future__ import annotations

import argparse

from services.site.site_options import (
    add_network_arguments,
    add_site_arguments,
    attach_clock,
    clock_from_args,
    make_injector,
    transport_from_args,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("leader", help="run the leader (haptic) site")
    add_site_arguments(parser, "leader")
    add_network_arguments(parser)
    parser.add_argument("--device", choices=["figure-eight"], default="figure-eight")
    parser.add_argument("--rate", type=float, default=1000.0, help="loop rate (Hz)")
    parser.add_argument("--duration", type=float, default=None, help="seconds, then exit")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from services.leader.scripted_device import FigureEightDevice
    from services.leader.site import LeaderSite
    from services.site.process import on_stop_signal
    from services.site.site import Site

    clock = clock_from_args(args)
    site = Site(
        "leader",
        args.session,
        transport_from_args(args, "leader"),
        clock=clock,
        injector=make_injector(args),
        seed=args.seed,
        rt_priority=args.rt_priority,
        parameters={"device": args.device, "rate_hz": args.rate},
    )
    with site:
        attach_clock(clock, site)
        leader = LeaderSite(
            site, FigureEightDevice(), rate_hz=args.rate, rt_priority=args.rt_priority
        )
        on_stop_signal(leader.stop)
        leader.run(args.duration)
        stats = leader.loop.statistics()
        print(
            f"leader: {stats.cycles} cycles, {stats.miss_pct:.3f} % deadline misses, "
            f"RTT p50 {leader.rtt.percentile(50):.0f} µs p99 {leader.rtt.percentile(99):.0f} µs"
        )
    return 0
