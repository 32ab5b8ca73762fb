"""`pleura anatomy`: the anatomy site (serve), and the offline synth / fit / show commands."""

from __future__ import annotations

import argparse
import threading
from pathlib import Path

from services.site.site_options import add_site_arguments, transport_from_args


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "anatomy", help="anatomy site: serve and fit models; synth, fit, show offline"
    )
    verbs = parser.add_subparsers(dest="anatomy_verb", metavar="COMMAND")
    _add_serve_arguments(parser)
    parser.set_defaults(run=serve)
    _add_serve_arguments(verbs.add_parser("serve", help="serve fits and models (the default)"))

    synth = verbs.add_parser("synth", help="sample a ground-truth subject and capture it")
    synth.add_argument("--subject", default="default", help="subject name")
    synth.add_argument("--seed", type=int, default=None, help="default: from the name")
    synth.add_argument("-o", "--out", type=Path, default=None, help="default: runs/subjects/NAME")
    synth.add_argument(
        "--closer",
        type=float,
        default=0.0,
        metavar="M",
        help="stand the subject M metres closer to the robot than its draw (set-up)",
    )
    synth.set_defaults(run=run_synth)

    fit = verbs.add_parser("fit", help="fit captures offline to an AnatomyModel .npz")
    fit.add_argument("--input", type=Path, required=True, help="captures folder (or its parent)")
    fit.add_argument("-o", "--out", type=Path, required=True, help="model .npz")
    fit.add_argument("--subject", default=None)
    fit.add_argument("--mode", choices=["fast", "baseline"], default="fast")
    fit.set_defaults(run=run_fit)

    show = verbs.add_parser("show", help="render a model (skin, ribs, tubes, exam points)")
    show.add_argument("model", type=Path)
    show.add_argument("-o", "--out", type=Path, default=None, help="PNG (default MODEL.png)")
    show.set_defaults(run=run_show)


def _add_serve_arguments(parser: argparse.ArgumentParser) -> None:
    add_site_arguments(parser, "anatomy")
    parser.add_argument("--model", type=Path, default=None, help="AnatomyModel .npz to serve")
    parser.add_argument(
        "--fit-captures",
        type=Path,
        default=None,
        metavar="DIR",
        help="fit these captures at start (as a fit request would) and serve the model",
    )
    parser.add_argument("--subject", default=None, help="subject id for --fit-captures")
    parser.set_defaults(run=serve)


def serve(args: argparse.Namespace) -> int:
    from services.anatomy.service.anatomy_site import AnatomySite
    from services.anatomy.service.fit_service import FitService
    from services.site.process import on_stop_signal
    from services.site.site import Site

    done = threading.Event()
    with Site(
        "anatomy", args.session, transport_from_args(args, "anatomy"), seed=args.seed
    ) as site:
        anatomy = AnatomySite(site)
        service = FitService(site, lambda session, model: anatomy.set_model(model, session))
        if args.model is not None:
            from services.anatomy.service.model_io import load_model

            anatomy.set_model(load_model(args.model))
            print(f"anatomy: serving model {anatomy.model.model_id}", flush=True)
        if args.fit_captures is not None:
            threading.Thread(
                target=_fit_at_start, args=(anatomy, args), name="fit-at-start", daemon=True
            ).start()
        on_stop_signal(done.set)
        while not done.wait(0.5):
            pass
        service.close()
    return 0


def _fit_at_start(anatomy, args: argparse.Namespace) -> None:
    from services.anatomy.capture.capture_io import load_captures
    from services.anatomy.fit.fit_pipeline import fit_anatomy
    from services.anatomy.service.commands import capture_folder

    folder = capture_folder(args.fit_captures)
    subject = args.subject or folder.parent.name
    outcome = fit_anatomy(load_captures(folder), subject)
    model = anatomy.set_model(outcome.model)
    print(
        f"anatomy: fitted {subject} in {model.timings_s.get('total_s', float('nan')):.1f} s, "
        f"model {model.model_id}",
        flush=True,
    )


def run_synth(args: argparse.Namespace) -> int:
    from services.anatomy.service.commands import synth

    out = args.out or Path("runs") / "subjects" / args.subject
    folder = synth(args.subject, args.seed, out, closer_m=args.closer)
    print(f"subject {args.subject}: ground truth in {folder / 'ground_truth'}, captures in "
          f"{folder / 'captures'}")  # fmt: skip
    return 0


def run_fit(args: argparse.Namespace) -> int:
    from services.anatomy.service.commands import fit

    model = fit(args.input, args.out, subject_id=args.subject, mode=args.mode)
    print(f"model {model.model_id} ({len(model.tubes)} rib tubes) written to {args.out}")
    return 0


def run_show(args: argparse.Namespace) -> int:
    from services.anatomy.service.commands import show

    out = args.out or args.model.with_suffix(".png")
    show(args.model, out)
    print(f"wrote {out}")
    return 0
