"""Command-line options every site shares: session name, Zenoh endpoints, clock, seed."""

from __future__ import annotations

import argparse
from pathlib import Path

from services.site.zenoh_config import TransportOptions

SITE_RT_PRIORITY = 20
"""The sites' SCHED_FIFO priority by default (`--rt-priority`): the 1 kHz loops and their
network threads, above the recorder and the network model's release threads (10)."""


def add_site_arguments(parser: argparse.ArgumentParser, site: str) -> None:
    group = parser.add_argument_group("site")
    group.add_argument("--session", default="default", help="session name (key prefix)")
    group.add_argument(
        "--zenoh-config",
        type=Path,
        default=None,
        help=f"Zenoh JSON5 config (default deploy/{site}.json5)",
    )
    group.add_argument("--mode", choices=["peer", "client"], default=None)
    group.add_argument(
        "--listen", action="append", default=[], metavar="ENDPOINT", help="e.g. tcp/0.0.0.0:7448"
    )
    group.add_argument(
        "--connect", action="append", default=[], metavar="ENDPOINT", help="e.g. tcp/10.0.0.2:7447"
    )
    group.add_argument("--seed", type=int, default=0, help="seed of every random choice")
    group.add_argument(
        "--rt-priority",
        type=int,
        default=SITE_RT_PRIORITY,
        metavar="P",
        help="run the 1 kHz loop under SCHED_FIFO priority P where the system allows it "
        "(Linux, root or CAP_SYS_NICE; the loop always sleeps between cycles); 0 turns it off",
    )
    group.add_argument(
        "--clock",
        choices=["wall", "lockstep"],
        default="wall",
        help="wall: real time; lockstep: the follower's simulation time drives the sites",
    )


def transport_from_args(args: argparse.Namespace, site: str) -> TransportOptions:
    options = TransportOptions.for_site(site)
    if args.zenoh_config is not None:
        options.config_file = args.zenoh_config
    options.mode = args.mode
    options.listen = list(args.listen)
    options.connect = list(args.connect)
    return options


def clock_from_args(
    args: argparse.Namespace,
    participants: list[str] | None = None,
    quantum: int = 1,
    lookahead: int | None = None,
):
    """The site's clock; `participants` makes this site the lockstep driver (running
    `quantum` cycles per hand-off, a participant's outputs applying `lookahead` cycles late)."""
    from services.site.clock import WallClock
    from services.site.lockstep import LockstepDriver, LockstepParticipant

    if args.clock == "wall":
        return WallClock()
    if participants is not None:
        return LockstepDriver(
            participants, period_ns=1_000_000, quantum=quantum, lookahead=lookahead
        )
    return LockstepParticipant()


def attach_clock(clock, site) -> None:
    """Lockstep clocks talk over the site's session once it is open."""
    attach = getattr(clock, "attach", None)
    if attach is not None:
        attach(site)


def add_network_arguments(parser: argparse.ArgumentParser) -> None:
    """The injected-network flags (--delay, --jitter, --loss, ...)."""
    from services.site.network_options import add_network_arguments as add

    add(parser)


def make_injector(args: argparse.Namespace):
    """The site's network model from the flags (identity when none is given)."""
    from services.site.network_injector import NetworkInjector
    from services.site.network_options import rules_from_args

    return NetworkInjector(rules_from_args(args), seed=args.seed)
