"""`pleura router`: a Zenoh router that sites on several machines connect to."""

from __future__ import annotations

import argparse
import threading
from pathlib import Path

from services.site.zenoh_config import DEPLOY_DIR, TransportOptions


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("router", help="run a Zenoh router (multi-machine set-ups)")
    parser.add_argument(
        "--zenoh-config", type=Path, default=DEPLOY_DIR / "router.json5", help="router config"
    )
    parser.add_argument(
        "--listen", action="append", default=[], metavar="ENDPOINT", help="e.g. tcp/0.0.0.0:7447"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from services.site.process import on_stop_signal
    from services.site.zenoh_config import open_session

    options = TransportOptions(config_file=args.zenoh_config, mode="router", listen=args.listen)
    done = threading.Event()
    with open_session(options) as session:
        on_stop_signal(done.set)
        where = ", ".join(args.listen) or str(args.zenoh_config)
        print(f"pleura router {session.zid()} running ({where}); Ctrl-C stops it", flush=True)
        while not done.wait(0.5):
            pass
    return 0
