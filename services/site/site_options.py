"""Command-line options every site shares: session name, Zenoh endpoints, clock, seed."""

from __future__ import annotations

import argparse
from pathlib import Path

from services.site.zenoh_config import TransportOptions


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


def transport_from_args(args: argparse.Namespace, site: str) -> TransportOptions:
    options = TransportOptions.for_site(site)
    if args.zenoh_config is not None:
        options.config_file = args.zenoh_config
    options.mode = args.mode
    options.listen = list(args.listen)
    options.connect = list(args.connect)
    return options
