"""`pleura gui`: the operator's web GUI (viser) for a session, in a process of its own."""

from __future__ import annotations

import argparse
import os

from services.gui.launcher import gui_address
from services.site.site_options import add_site_arguments, transport_from_args

DEFAULT_PORT = 8080


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("gui", help="web GUI: model, probe, fixtures, images, exam")
    add_site_arguments(parser, "gui")
    parser.add_argument("--host", default="0.0.0.0", help="HTTP address to serve on")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="HTTP port")
    parser.add_argument("--rate", type=float, default=30.0, help="display updates per second")
    parser.add_argument("--budget", type=float, default=120.0, help="seconds per exam point")
    parser.add_argument("--duration", type=float, default=None, help="seconds, then exit")
    parser.add_argument(
        "--nice", type=int, default=5, help="CPU niceness (the 1 kHz loops must not feel it)"
    )
    parser.set_defaults(run=run)


def transport(args: argparse.Namespace):
    """deploy/gui.json5 when there is one, else the recorder's (a peer of the hub)."""
    from services.site.zenoh_config import TransportOptions

    options = transport_from_args(args, "gui")
    if options.config_file is None:
        options.config_file = TransportOptions.for_site("recorder").config_file
    return options


def run(args: argparse.Namespace) -> int:
    import threading

    import viser

    from services.gui.app import GuiApp
    from services.gui.feed import GuiFeed
    from services.site.process import on_stop_signal
    from services.site.site import Site

    if args.nice:
        os.nice(args.nice)  # before the session and the server start: their threads inherit it
    site = Site("gui", args.session, transport(args), seed=args.seed, parameters=vars_of(args))
    stop = threading.Event()
    with site:
        server = viser.ViserServer(host=args.host, port=args.port, verbose=False)
        feed = GuiFeed(site)
        app = GuiApp(server, feed, budget_s=args.budget)
        on_stop_signal(stop.set)
        if args.duration is not None:
            threading.Timer(args.duration, stop.set).start()
        port = server.get_port()
        busy = "" if port == args.port else f" (port {args.port} was busy)"
        print(f"gui: session {args.session!r} on {gui_address(args.host, port)}{busy}", flush=True)
        try:
            app.run(stop, args.rate)
        finally:
            feed.close()
            server.stop()
        print(f"gui: {app.frames} display frames", flush=True)
    return 0


def vars_of(args: argparse.Namespace) -> dict:
    return {"port": args.port, "rate_hz": args.rate, "budget_s": args.budget}
