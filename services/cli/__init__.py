"""The `pleura` command: one verb per site or tool, each a long-running process or a report.

The application tier's entry point. Each verb module here (`services/cli/<verb>.py`) parses
its arguments and calls the site or library that does the work; nothing imports a verb
module. The heavy imports happen when a verb runs, not when the CLI starts.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

VERB_MODULES = [
    "services.cli.leader",
    "services.cli.follower",
    "services.cli.ultrasound",
    "services.cli.anatomy",
    "services.cli.recorder",
    "services.cli.net",
    "services.cli.router",
    "services.cli.cameras",
    "services.cli.gui",
    "services.cli.demo",
    "services.cli.bench",
    "services.cli.study",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pleura",
        description="Anatomy-aware teleoperated lung ultrasound over Zenoh.",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    subparsers = parser.add_subparsers(dest="verb", metavar="VERB")
    subparsers.required = True
    for name in VERB_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is not None and (name == exc.name or name.startswith(exc.name + ".")):
                continue  # that service (or its package) is not there: no verbs from it
            raise
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    try:
        return int(args.run(args) or 0)
    except KeyboardInterrupt:
        return 130
    except (ValueError, FileNotFoundError) as exc:
        print(f"pleura {args.verb}: error: {exc}", file=sys.stderr)
        return 2

