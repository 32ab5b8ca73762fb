"""`pleura anatomy`: the anatomy site, and the offline synth / fit / show commands."""

from __future__ import annotations

import argparse
import threading
from pathlib import Path

from services.site.site_options import add_site_arguments, transport_from_args


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("anatomy", help="anatomy site: serve models, synth, fit, show")
    add_site_arguments(parser, "anatomy")
    parser.add_argument("--model", type=Path, default=None, help="AnatomyModel .npz to serve")
    parser.set_defaults(run=serve)
    verbs = parser.add_subparsers(dest="anatomy_verb", metavar="COMMAND")
    serve_parser = verbs.add_parser("serve", help="serve the session's model (the default)")
    add_site_arguments(serve_parser, "anatomy")
    serve_parser.add_argument("--model", type=Path, default=None)
    serve_parser.set_defaults(run=serve)


def serve(args: argparse.Namespace) -> int:
    from services.anatomy.site import AnatomySite
    from services.site.process import on_stop_signal
    from services.site.site import Site

    done = threading.Event()
    with Site(
        "anatomy", args.session, transport_from_args(args, "anatomy"), seed=args.seed
    ) as site:
        anatomy = AnatomySite(site)
        if args.model is not None:
            from services.anatomy.model_io import load_model

            anatomy.set_model(load_model(args.model))
        on_stop_signal(done.set)
        while not done.wait(0.5):
            pass
    return 0
