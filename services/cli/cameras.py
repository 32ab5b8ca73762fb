"""`pleura cameras`: the follower's two tripod views, JPEG frames at a low rate."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from services.site.site_options import add_site_arguments, transport_from_args


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "cameras", help="fixed camera views of the follower's scene (MuJoCo offscreen)"
    )
    add_site_arguments(parser, "cameras")
    parser.add_argument(
        "--skin",
        type=Path,
        default=None,
        metavar="DIR",
        help="the follower's patient (the same as `pleura follower --skin DIR`; default: "
        "the analytic chest)",
    )
    parser.add_argument("--rate", type=float, default=10.0, help="frames per second, all views")
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    parser.add_argument("--quality", type=int, default=80, help="JPEG quality")
    parser.add_argument("--duration", type=float, default=None, help="seconds, then exit")
    parser.add_argument(
        "--nice", type=int, default=10, help="CPU niceness (the 1 kHz loops must not feel it)"
    )
    parser.set_defaults(run=run)


def transport(args: argparse.Namespace):
    """deploy/cameras.json5 when there is one, else the recorder's (a peer of the hub)."""
    from services.site.zenoh_config import TransportOptions

    options = transport_from_args(args, "cameras")
    if options.config_file is None:
        options.config_file = TransportOptions.for_site("recorder").config_file
    return options


def run(args: argparse.Namespace) -> int:
    if args.nice:
        os.nice(args.nice)  # before the session opens: Zenoh's threads inherit it
    os.environ.setdefault("MUJOCO_GL", "osmesa")  # before MuJoCo loads its GL backend
    from services.cameras.scene_renderer import SceneRenderer
    from services.cameras.site import CameraSite
    from services.cameras.viewpoints import tripod_views
    from services.follower.simulation.simulated_arm import build_simulated_arm, load_skin
    from services.site.process import on_stop_signal
    from services.site.site import Site

    skin = load_skin(args.skin) if args.skin is not None else None
    arm = build_simulated_arm(skin)
    scene = arm.scene
    views = tripod_views(scene.skin.center, scene.skin.outward_normal)
    renderer = SceneRenderer(scene.model, scene.joint_qpos, args.width, args.height)
    site = Site(
        "cameras",
        args.session,
        transport(args),
        seed=args.seed,
        parameters={
            "skin": str(args.skin) if args.skin else "analytic chest",
            "rate_hz": args.rate,
            "size": [args.width, args.height],
            "views": [v.__dict__ for v in views],
        },
    )
    with site:
        cameras = CameraSite(site, renderer, views, arm.q0, args.rate, args.quality)
        on_stop_signal(cameras.stop)
        try:
            cameras.run(args.duration)
        finally:
            cameras.close()
        ms = sorted(cameras.render_ms) or [float("nan")]
        print(
            f"cameras: {cameras.published} frames, render+encode p50 {ms[len(ms) // 2]:.1f} ms",
            flush=True,
        )
    return 0
