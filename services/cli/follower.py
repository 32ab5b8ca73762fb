"""`pleura follower`: the robot site (simulated iiwa 14); `pleura estop`: stop it at once."""

from __future__ import annotations

import argparse
from pathlib import Path

from services.site.site_options import (
    add_network_arguments,
    add_site_arguments,
    attach_clock,
    clock_from_args,
    make_injector,
    transport_from_args,
)

VF_SOLVERS = ["active-set", "daqp", "quadprog", "osqp"]
"""services.vf.qp_solver.SOLVERS, default first (spelt out: parsing must not import numba)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("follower", help="run the follower (robot) site")
    add_site_arguments(parser, "follower")
    add_network_arguments(parser)
    parser.add_argument("--rate", type=float, default=1000.0, help="loop rate (Hz)")
    parser.add_argument("--duration", type=float, default=None, help="seconds, then exit")
    parser.add_argument(
        "--lockstep-participants",
        default="leader",
        help="comma-separated sites the lockstep clock waits for (with --clock lockstep)",
    )
    parser.add_argument(
        "--lockstep-quantum",
        type=int,
        default=1,
        metavar="CYCLES",
        help="with --clock lockstep: cycles the follower runs per hand-off (default 1; see "
        "docs/lockstep.md)",
    )
    parser.add_argument(
        "--lockstep-lookahead",
        type=int,
        default=None,
        metavar="CYCLES",
        help="with --clock lockstep: cycles the leader's commands take to apply, at least the "
        "quantum (default: the quantum; two quanta let leader and follower run in parallel)",
    )
    parser.add_argument("--estop", action="store_true", help="start e-stopped (no motion)")
    parser.add_argument(
        "--skin",
        type=Path,
        default=None,
        metavar="PATH",
        help="ground-truth patient: an `anatomy synth` folder or a skin mesh in the base "
        "frame (default: the built-in analytic chest)",
    )
    parser.add_argument(
        "--vf",
        choices=["on", "off"],
        default="on",
        help="virtual fixtures at start (switch at run time with `pleura vf on|off`); they "
        "act once an AnatomyModel is published on the session",
    )
    parser.add_argument(
        "--vf-solver",
        choices=VF_SOLVERS,
        default=VF_SOLVERS[0],
        help="QP solver of both fixtures (default: the fastest exact one on this machine)",
    )
    parser.add_argument(
        "--vf-params",
        type=Path,
        default=None,
        metavar="JSON",
        help="a JSON object of VFParams fields to change (services/vf/params.py), e.g. "
        '\'{"cue_amplitude_n": 0.6}\'; the cue parameters reach the leader in VFStatus',
    )
    parser.add_argument(
        "--expected-delay",
        default=None,
        metavar="D",
        help="one-way command delay the link grading expects, e.g. 50ms (default: the "
        "delay this site injects on leader/cmd)",
    )
    parser.set_defaults(run=run)

    vf = subparsers.add_parser("vf", help="switch the follower's virtual fixtures on or off")
    add_site_arguments(vf, "leader")
    vf.add_argument("state", choices=["on", "off"])
    vf.set_defaults(run=run_vf)

    estop = subparsers.add_parser("estop", help="e-stop the follower of a session (or release)")
    add_site_arguments(estop, "leader")
    estop.add_argument("--release", action="store_true", help="release a previous e-stop")
    estop.add_argument("--reason", default="operator")
    estop.set_defaults(run=run_estop)


def _expected_delay_s(args: argparse.Namespace, injector, session: str) -> tuple[float, float]:
    from schemas import SessionKeys

    if args.expected_delay is not None:
        from services.site.network_options import parse_duration_ms

        return parse_duration_ms(args.expected_delay, "--expected-delay") / 1e3, 0.0
    rule = injector.rule_for(SessionKeys(session).leader_cmd, "in")
    if rule is None:
        return 0.0, 0.0
    return rule.delay_ms / 1e3, rule.jitter_ms / 1e3


def vf_params(path: Path | None):
    """The VFParams of `--vf-params`: the paper's defaults with the file's fields changed."""
    import json

    from services.vf.params import VFParams

    if path is None:
        return VFParams()
    changes = json.loads(Path(path).read_text())
    try:
        return VFParams(**changes)
    except TypeError as exc:  # an unknown field
        raise ValueError(f"{path}: {exc}") from exc


def run(args: argparse.Namespace) -> int:
    import dataclasses
    import threading

    from services.follower.core.connection_quality import ConnectionQualityConfig
    from services.follower.core.fixture_slot import FixtureSlot
    from services.follower.core.follower_core import FollowerCoreConfig
    from services.follower.core.safety_gate import SafetyConfig
    from services.follower.simulation.simulated_arm import build_simulated_arm
    from services.follower.site.follower_site import FollowerSite
    from services.follower.site.geometry_files import GeometryFiles
    from services.site.process import on_stop_signal
    from services.site.site import Site

    participants = [p for p in args.lockstep_participants.split(",") if p]
    clock = clock_from_args(
        args, participants, quantum=args.lockstep_quantum, lookahead=args.lockstep_lookahead
    )
    injector = make_injector(args)
    delay_s, jitter_s = _expected_delay_s(args, injector, args.session)
    lookahead_ns = getattr(clock, "lookahead_ns", 0)
    if lookahead_ns:  # lockstep: commands apply one lookahead late (half of it per way)
        delay_s += lookahead_ns / 2e9
    config = FollowerCoreConfig(
        safety=SafetyConfig(
            link=ConnectionQualityConfig(configured_delay_s=delay_s, configured_jitter_s=jitter_s)
        )
    )
    params = vf_params(args.vf_params)
    site = Site(
        "follower",
        args.session,
        transport_from_args(args, "follower"),
        clock=clock,
        injector=injector,
        seed=args.seed,
        rt_priority=args.rt_priority,
        parameters={
            "rate_hz": args.rate,
            "robot": "simulated KUKA LBR iiwa 14 R820 + probe (MuJoCo)",
            "impedance": config.impedance.__dict__,
            "expected_delay_s": delay_s,
            "command_timeout_s": config.safety.command_timeout_s,
            "vf": args.vf,
            "vf_solver": args.vf_solver,
            "vf_params": dataclasses.asdict(params),
        },
    )
    from services.follower.simulation.simulated_arm import load_skin

    arm = build_simulated_arm(load_skin(args.skin) if args.skin is not None else None)
    with site:
        attach_clock(clock, site)
        fixtures = FixtureSlot(
            params,
            solver=args.vf_solver,
            enabled=args.vf == "on",
            transfer=GeometryFiles(),
        )
        follower = FollowerSite(
            site,
            arm,
            config,
            fixtures=fixtures,
            rate_hz=args.rate,
            rt_priority=args.rt_priority,
            estopped=args.estop,
        )
        # A model already published on the session (late joiner): ask for it meanwhile.
        threading.Thread(target=follower.fetch_model, name="fetch-model", daemon=True).start()
        on_stop_signal(follower.stop)
        try:
            follower.run(args.duration)
        finally:
            follower.close()
        stats = follower.loop.statistics()
        print(
            f"follower: {stats.cycles} cycles, {stats.miss_pct:.3f} % deadline misses, "
            f"max |F| {follower.max_force_n:.2f} N, mode {follower.core.gate.mode}"
        )
    return 0


def _to_the_follower(publisher, send, timeout_s: float = 3.0) -> bool:
    """Send once the follower's subscription matches (within `timeout_s`); True if it did.
    Sent either way: a follower may be there and only slow to be matched."""
    import time

    deadline = time.monotonic() + timeout_s
    while not publisher.matched and time.monotonic() < deadline:
        time.sleep(0.02)
    matched = publisher.matched
    send()
    time.sleep(0.2)  # the samples leave before the session closes
    return matched


def _nobody(key: str) -> int:
    print(f"pleura: no follower subscribes to {key}: is one running on this session?")
    return 1


def run_vf(args: argparse.Namespace) -> int:
    from schemas import VFSwitch
    from services.site.site import Site

    with Site(
        "vf-switch", args.session, transport_from_args(args, "leader"), stats_period_s=0
    ) as site:
        publisher = site.publisher(site.keys.vf_switch, VFSwitch)
        sent = _to_the_follower(
            publisher, lambda: publisher.publish(enabled=args.state == "on", source="cli")
        )
    if not sent:
        return _nobody(site.keys.vf_switch)
    print(f"virtual fixtures {args.state}")
    return 0


def run_estop(args: argparse.Namespace) -> int:
    from schemas import EStop
    from services.site.qos import StreamKind
    from services.site.site import Site

    with Site("estop", args.session, transport_from_args(args, "leader"), stats_period_s=0) as site:
        publisher = site.publisher(site.keys.estop, EStop, StreamKind.EVENT)

        def send() -> None:
            for _ in range(3):  # a few times: an e-stop must not hinge on one sample
                publisher.publish(engaged=not args.release, source="cli", reason=args.reason)

        sent = _to_the_follower(publisher, send)
    if not sent:
        return _nobody(site.keys.estop)
    print("e-stop released" if args.release else "e-stop sent")
    return 0
