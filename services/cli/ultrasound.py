"""`pleura us`: the simulated ultrasound of the follower site, in a process of its own."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from services.site.site_options import (
    add_site_arguments,
    attach_clock,
    clock_from_args,
    transport_from_args,
)

DEFAULT_SUBJECT = Path("runs") / "subjects" / "default"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "us", help="simulated ultrasound: B-mode frames and acquisition validity (ground truth)"
    )
    add_site_arguments(parser, "ultrasound")
    parser.add_argument(
        "--subject",
        type=Path,
        default=DEFAULT_SUBJECT,
        metavar="DIR",
        help="ground-truth subject (`anatomy synth` folder); the follower must run on the "
        "same one (`pleura follower --skin DIR`). Default: %(default)s",
    )
    parser.add_argument(
        "--phantom",
        action="store_true",
        help="image the built-in flat ribbed phantom instead of a subject (tests, demos)",
    )
    parser.add_argument("--rate", type=float, default=25.0, help="frames per second (20–30)")
    parser.add_argument("--duration", type=float, default=None, help="seconds, then exit")
    parser.add_argument(
        "--nice",
        type=int,
        default=10,
        help="CPU niceness of this process (the follower's 1 kHz loop must not feel it)",
    )
    parser.set_defaults(run=run)


def transport(args: argparse.Namespace):
    """The site's Zenoh options: deploy/ultrasound.json5 when there is one, else the
    recorder's (a peer that connects to the follower's hub, which is what this site needs)."""
    from services.site.zenoh_config import TransportOptions

    options = transport_from_args(args, "ultrasound")
    if options.config_file is None:
        options.config_file = TransportOptions.for_site("recorder").config_file
    return options


def rt_priority(args: argparse.Namespace) -> int | None:
    """Live, this site runs in ordinary scheduling (niced): the 1 kHz loops must not feel a
    frame's synthesis. On the lockstep clock every site waits for its frames, so it takes
    the sites' real-time priority (--rt-priority): in ordinary scheduling, next to
    real-time sites, its ticks reached it 3-10 ms late (docs/lockstep.md)."""
    if args.clock != "lockstep":
        return None
    return args.rt_priority or None


def build_simulator(args: argparse.Namespace):
    from services.ultrasound.ground_truth_scene import scene_from_ribs
    from services.ultrasound.simulator import UltrasoundSimulator

    if args.phantom:
        from services.ultrasound.phantom import flat_phantom

        ph = flat_phantom()
        scene = scene_from_ribs(ph.skin, ph.ribs, ph.curves, name="phantom")
    else:
        from services.ultrasound.ground_truth_io import load_ground_truth

        scene = load_ground_truth(args.subject)
    return UltrasoundSimulator(scene, seed=args.seed)


def run(args: argparse.Namespace) -> int:
    from services.site.process import on_stop_signal
    from services.site.site import Site
    from services.ultrasound.site import UltrasoundSite

    if args.nice:
        os.nice(args.nice)  # before the session opens: Zenoh's threads inherit it
    simulator = build_simulator(args)
    clock = clock_from_args(args)
    array = simulator.array
    site = Site(
        "ultrasound",
        args.session,
        transport(args),
        clock=clock,
        seed=args.seed,
        parameters={
            "subject": "phantom" if args.phantom else str(args.subject),
            "rate_hz": args.rate,
            "array": dict(array.__dict__),
            "validity": simulator.rule.__dict__,
            "contact": simulator.contact.__dict__,
        },
        rt_priority=rt_priority(args),
    )
    with site:
        attach_clock(clock, site)
        us = UltrasoundSite(site, simulator, rate_hz=args.rate)
        on_stop_signal(us.stop)
        us.run(args.duration)
        p50, p99 = us.synthesis_ms()
        print(
            f"ultrasound: {us.published} frames, synthesis p50 {p50:.1f} ms p99 {p99:.1f} ms, "
            f"{us.hold.acquisitions} valid acquisitions",
            flush=True,
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    """`python -m services.cli.ultrasound ...` until the verb is registered in `pleura`."""
    parser = argparse.ArgumentParser(prog="pleura")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    raise SystemExit(main())
