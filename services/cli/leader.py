"""`pleura leader`: the haptic site, with a scripted, virtual-operator or replayed device."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from services.site.site_options import (
    add_network_arguments,
    add_site_arguments,
    attach_clock,
    clock_from_args,
    make_injector,
    transport_from_args,
)

DEVICES = ["figure-eight", "virtual-operator", "replay", "browser"]


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("leader", help="run the leader (haptic) site")
    add_site_arguments(parser, "leader")
    add_network_arguments(parser)
    parser.add_argument("--device", choices=DEVICES, default="figure-eight")
    parser.add_argument("--rate", type=float, default=1000.0, help="loop rate (Hz)")
    parser.add_argument("--duration", type=float, default=None, help="seconds, then exit")
    operator = parser.add_argument_group("virtual operator and exam")
    operator.add_argument(
        "--profile", default="expert", help="operator profile: naive, expert or a JSON file"
    )
    operator.add_argument(
        "--subject",
        type=Path,
        default=None,
        help="ground-truth folder of the simulated patient: the baseline operator's camera "
        "view of the points and the examiner's scoring positions",
    )
    operator.add_argument("--exam", action="store_true", help="run the exam protocol")
    operator.add_argument("--points", default="all", help="all, a count, or names (R2,R4,L2,L4)")
    operator.add_argument(
        "--vf",
        choices=["on", "off"],
        default="on",
        help="the exam's condition: on = the anatomy view (fitted model's points), off = "
        "the baseline (camera views of the patient)",
    )
    operator.add_argument("--budget", type=float, default=120.0, help="seconds per point")
    operator.add_argument(
        "--expected-delay",
        type=float,
        default=None,
        help="one-way delay (s) the force rendering assumes (default: RTT/2 as measured)",
    )
    gui = parser.add_argument_group("web GUI")
    gui.add_argument(
        "--gui",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="serve the web GUI (`pleura gui`) as a child process (default: on with "
        "--device browser, off otherwise)",
    )
    gui.add_argument("--gui-port", type=int, default=8080, help="the GUI's HTTP port")
    replay = parser.add_argument_group("replay")
    replay.add_argument("--replay", type=Path, default=None, help="MCAP with a leader/cmd stream")
    replay.add_argument("--replay-absolute", action="store_true", help="do not re-index on TCP")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from services.leader.site import LeaderSite
    from services.site.process import on_stop_signal
    from services.site.site import Site

    if args.exam and args.device != "virtual-operator":
        raise ValueError("--exam needs --device virtual-operator (a person runs it from the GUI)")
    clock = clock_from_args(args)
    site = Site(
        "leader",
        args.session,
        transport_from_args(args, "leader"),
        clock=clock,
        injector=make_injector(args),
        seed=args.seed,
        rt_priority=args.rt_priority,
        parameters={"device": args.device, "rate_hz": args.rate, "profile": args.profile},
    )
    with site:
        attach_clock(clock, site)
        device, exam = device_and_exam(args, site)
        leader = LeaderSite(
            site,
            device,
            rate_hz=args.rate,
            rt_priority=args.rt_priority,
            exam=exam,
            expected_delay_s=args.expected_delay,
        )
        on_stop_signal(leader.stop)
        gui = _start_gui(args)
        if exam is not None:
            leader.run_exam(timeout_s=args.duration)
        else:
            leader.run(args.duration)
        stats = leader.loop.statistics()
        print(
            f"leader: {stats.cycles} cycles, {stats.miss_pct:.3f} % deadline misses, "
            f"RTT p50 {leader.rtt.percentile(50):.0f} µs p99 {leader.rtt.percentile(99):.0f} µs"
        )
        if exam is not None and exam.result is not None:
            result = exam.result
            print(
                f"exam: {len(result.points) - result.failures}/{len(result.points)} points valid, "
                f"total {result.total_s:.1f} s"
            )
            print("exam result: " + json.dumps(result.model_dump(exclude={"epoch"}), default=str))
        device.close()
        if gui is not None:
            gui.stop()
    return 0


def _start_gui(args: argparse.Namespace):
    """The web GUI as a child process (never a thread of this 1 kHz site)."""
    if not (args.gui if args.gui is not None else args.device == "browser"):
        return None
    from services.gui.launcher import GuiProcess, gui_address, gui_command

    argv = gui_command(args.session, args.gui_port, args.connect, ["--budget", str(args.budget)])
    gui = GuiProcess(argv).start()
    print(f"leader: GUI on {gui_address('0.0.0.0', args.gui_port)}", flush=True)
    return gui


def device_and_exam(args: argparse.Namespace, site):
    """The device and the exam runner (or None) that `pleura leader ARGS` drives on `site`:
    what `--device` and `--exam` choose."""
    if args.device == "figure-eight":
        from services.leader.scripted_device import FigureEightDevice

        return FigureEightDevice(), None
    if args.device == "browser":
        from schemas import GuiInput
        from services.leader.browser_device import BrowserDevice

        device = BrowserDevice(site.subscribe_latest(site.keys.leader_gui_input, GuiInput))
        if not args.exam:
            return device, None
        # A person runs the exam: the GUI shows the point, its timer and the verdicts.
        truth = _ground_truth(args.subject)
        return device, _exam_runner(args, site, None, truth, operator_name="person")
    if args.device == "replay":
        from services.leader.leader_recording import read_leader_commands
        from services.leader.replay_device import ReplayDevice

        if args.replay is None:
            raise ValueError("--device replay needs --replay FILE.mcap")
        commands = read_leader_commands(args.replay)
        return ReplayDevice(commands, absolute=args.replay_absolute), None
    return _virtual_operator(args, site)


def _virtual_operator(args: argparse.Namespace, site):
    from schemas import AnatomyModel
    from services.leader.operator_belief import OperatorBelief
    from services.leader.operator_profile import load_profile
    from services.leader.virtual_operator import VirtualOperator

    profile = load_profile(args.profile)
    truth = _ground_truth(args.subject)
    if args.vf == "on":
        import time

        model, deadline = None, time.monotonic() + 60.0
        while model is None and time.monotonic() < deadline:
            # A fresh session may not have met the anatomy site yet: ask again.
            model = site.query_latest(site.keys.anatomy_latest, AnatomyModel, timeout_s=2.0)
            if model is None:
                time.sleep(0.5)
        if model is None:
            raise ValueError("no anatomy model in the session: is `pleura anatomy` running?")
        belief = OperatorBelief.anatomy_view(model.exam_points, profile, args.seed)
    else:
        if truth is None:
            raise ValueError("--vf off (baseline) needs --subject: the operator's camera view")
        belief = OperatorBelief.baseline(truth, profile, args.seed)
    operator = VirtualOperator(belief, profile, seed=args.seed)
    if not args.exam:
        return operator, None
    name = profile.name if hasattr(profile, "name") else str(args.profile)
    return operator, _exam_runner(args, site, operator, truth, operator_name=name)


def _ground_truth(subject: Path | None):
    """name → (position, inward normal) of the simulated patient's exam points, or None."""
    if subject is None:
        return None
    import numpy as np

    from services.anatomy.synthetic.subject_folder import ground_truth_folder
    from services.leader.operator_belief import ground_truth_points

    with np.load(ground_truth_folder(subject) / "anatomy.npz") as data:
        return ground_truth_points(data)


def _exam_runner(args: argparse.Namespace, site, operator, truth, operator_name: str):
    """The exam protocol, stepped from the leader's loop. `operator` None: a person holds
    the device. Without `--subject` any valid acquisition counts (nothing to score against)."""
    from services.exam.points import parse_points
    from services.exam.protocol import ExamPlan
    from services.leader.exam_runner import ExamRunner

    plan = ExamPlan(parse_points(args.points), budget_s=args.budget)
    scoring = None if truth is None else {name: p for name, (p, _) in truth.items()}
    return ExamRunner(
        site,
        operator,
        plan,
        vf_enabled=args.vf == "on",
        exam_id=f"{args.session}-{site.epoch:x}",
        scoring_points=scoring,
        operator_name=operator_name,
        seed=args.seed,
    )
