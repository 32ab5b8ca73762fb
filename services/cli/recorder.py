"""Verbs of the recorder: `pleura record`, `pleura replay`, `pleura inspect`."""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from pathlib import Path

from services.site.site_options import add_site_arguments, transport_from_args


def register(subparsers: argparse._SubParsersAction) -> None:
    _register_record(subparsers)
    _register_replay(subparsers)
    _register_inspect(subparsers)
    _register_plot(subparsers)


# -- plot ---------------------------------------------------------------------------------
def _register_plot(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("plot", help="figures from a recording")
    kinds = parser.add_subparsers(dest="plot_kind", metavar="KIND")
    kinds.required = True
    fixtures = kinds.add_parser(
        "fixtures", help="reference vs constrained position and orientation over time"
    )
    fixtures.add_argument("file", type=Path, help="MCAP recording")
    fixtures.add_argument(
        "-o", "--output", type=Path, default=None, help="PNG (default FILE.fixtures.png)"
    )
    fixtures.add_argument("--session", default=None, help="only this session's keys")
    fixtures.set_defaults(run=_run_plot_fixtures)
    path = kinds.add_parser("path", help="the probe's path over the ribs (front view)")
    path.add_argument("file", type=Path, help="MCAP recording")
    path.add_argument("-o", "--output", type=Path, default=None, help="PNG (default FILE.path.png)")
    path.add_argument("--session", default=None, help="only this session's keys")
    path.add_argument(
        "--subject",
        type=Path,
        default=None,
        help="ground-truth folder of the simulated patient: its ribs drawn dotted",
    )
    path.set_defaults(run=_run_plot_path)


def _run_plot_fixtures(args: argparse.Namespace) -> int:
    from services.recorder.recording_figures import draw_fixtures_figure

    out = args.output or args.file.with_suffix(".fixtures.png")
    print(draw_fixtures_figure(args.file, out, args.session))
    return 0


def _run_plot_path(args: argparse.Namespace) -> int:
    from services.recorder.recording_figures import draw_probe_path_figure

    out = args.output or args.file.with_suffix(".path.png")
    print(draw_probe_path_figure(args.file, out, args.subject, args.session))
    return 0


# -- record ---------------------------------------------------------------------------------
def _register_record(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "record",
        help="record every sample on pleura/** (or --keys) to MCAP",
        description="Record Zenoh samples to MCAP until Ctrl-C/SIGTERM (or --duration).",
    )
    parser.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        help="MCAP file (default pleura_YYYYmmdd-HHMMSS.mcap)",
    )
    parser.add_argument(
        "--keys",
        nargs="+",
        action="extend",
        default=[],
        metavar="EXPR",
        help="key expressions to record (default pleura/**, or pleura/SESSION/** with --session)",
    )
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S", help="stop by itself after S seconds"
    )
    parser.add_argument(
        "--queue-size",
        type=int,
        default=65536,
        help="samples held between Zenoh and the writer (full: counted, dropped)",
    )
    parser.add_argument(
        "--chunk-size",
        type=int,
        default=1 << 20,
        metavar="BYTES",
        help="close an MCAP chunk at this size",
    )
    parser.add_argument(
        "--chunk-interval",
        type=float,
        default=1.0,
        metavar="S",
        help="close an MCAP chunk after S seconds: what a SIGKILL can lose",
    )
    parser.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd")
    parser.add_argument("--throttle-ms", type=float, default=0.0, help=argparse.SUPPRESS)
    add_site_arguments(parser, "recorder")
    # SCHED_FIFO, but below the 1 kHz sites (20) and their network threads: a recorder busy
    # with a burst never holds a core a loop wants; it still comes before ordinary processes.
    parser.set_defaults(run=run_record, session=None, rt_priority=RECORDER_RT_PRIORITY)


RECORDER_RT_PRIORITY = 10


def run_record(args: argparse.Namespace) -> int:
    from schemas import SessionKeys
    from services.recorder.recorder import ALL_KEYS, Recorder, RecorderOptions
    from services.site.process import on_stop_signal

    keys = list(args.keys) or ([SessionKeys(args.session).all] if args.session else [ALL_KEYS])
    output = args.output or Path(time.strftime("pleura_%Y%m%d-%H%M%S.mcap"))
    options = RecorderOptions(
        output=output,
        keys=keys,
        transport=transport_from_args(args, "recorder"),
        session=args.session,
        queue_size=args.queue_size,
        chunk_size=args.chunk_size,
        chunk_interval_s=args.chunk_interval,
        compression=args.compression,
        throttle_s=args.throttle_ms / 1e3,
        rt_priority=getattr(args, "rt_priority", None),
    )
    done = threading.Event()
    recorder = Recorder(options)
    on_stop_signal(done.set)
    recorder.start()
    try:
        print(f"pleura record: recording {' '.join(keys)} to {output} (ready)", flush=True)
        deadline = None if args.duration is None else time.monotonic() + args.duration
        while not done.wait(0.1):
            recorder.poll()
            if deadline is not None and time.monotonic() >= deadline:
                break
    finally:
        summary = recorder.stop()
    summary["bytes"] = output.stat().st_size
    if summary.get("dropped"):
        print(f"pleura record: {summary['dropped']} samples dropped (queue full)", file=sys.stderr)
    print(json.dumps(summary), flush=True)
    return 0


# -- replay ---------------------------------------------------------------------------------
def _register_replay(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "replay",
        help="republish a recording with its original timing",
        description="Republish an MCAP recording on its keys (ros2 bag play conventions).",
    )
    parser.add_argument("file", type=Path, help="MCAP recording")
    parser.add_argument("-r", "--rate", type=float, default=1.0, help="speed factor")
    parser.add_argument("-l", "--loop", action="store_true", help="loop until stopped")
    parser.add_argument(
        "--loops",
        type=int,
        default=None,
        metavar="N",
        help="play N passes (each after the first with new sender epochs)",
    )
    parser.add_argument(
        "--keys",
        "--topics",
        nargs="+",
        action="extend",
        default=[],
        metavar="EXPR",
        dest="keys",
        help="replay only keys matching these",
    )
    parser.add_argument(
        "--exclude",
        "--exclude-topics",
        nargs="+",
        action="extend",
        default=[],
        metavar="EXPR",
        dest="exclude",
        help="skip keys matching these",
    )
    parser.add_argument(
        "--start",
        "--start-offset",
        type=float,
        default=0.0,
        metavar="S",
        dest="start",
        help="start S seconds into the recording",
    )
    parser.add_argument(
        "--duration",
        "--playback-duration",
        type=float,
        default=None,
        metavar="S",
        dest="duration",
        help="play S seconds of the recording",
    )
    parser.add_argument(
        "--remap-session",
        default=None,
        metavar="NEW",
        help="publish pleura/OLD/... keys as pleura/NEW/...",
    )
    parser.add_argument(
        "--delay",
        type=float,
        default=0.0,
        metavar="S",
        help="wait S seconds before the first message",
    )
    parser.add_argument(
        "--wait-matching",
        type=float,
        default=0.0,
        metavar="S",
        help="wait up to S seconds for a subscriber on every key",
    )
    parser.add_argument(
        "--congestion",
        choices=["live", "block"],
        default="live",
        help="live: each key's live QoS (control streams drop when congested); block: never drop",
    )
    add_site_arguments(parser, "replay")
    parser.set_defaults(run=run_replay, session=None)


def run_replay(args: argparse.Namespace) -> int:
    from schemas import SessionKeys
    from services.recorder.replay import Replayer, ReplayOptions
    from services.site.process import on_stop_signal

    if not args.file.exists():
        raise FileNotFoundError(f"{args.file} does not exist")
    loops = args.loops if args.loops is not None else (0 if args.loop else 1)
    keys = list(args.keys) or ([SessionKeys(args.session).all] if args.session else [])
    options = ReplayOptions(
        path=args.file,
        transport=transport_from_args(args, "replay"),
        rate=args.rate,
        loops=loops,
        keys=keys,
        exclude=list(args.exclude),
        start_s=args.start,
        duration_s=args.duration,
        remap_session=args.remap_session,
        delay_s=args.delay,
        wait_matching_s=args.wait_matching,
        rt_priority=getattr(args, "rt_priority", None),
        congestion=args.congestion,
    )
    replayer = Replayer(options)
    on_stop_signal(replayer.stop)
    report = replayer.run()
    print(json.dumps(report.as_dict()), flush=True)
    return 0


# -- inspect --------------------------------------------------------------------------------
def _register_inspect(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "inspect",
        help="print channels, counts, rates, gaps and metadata of a recording",
        description="Summarise an MCAP recording; --recover rewrites an unfinished one.",
    )
    parser.add_argument("file", type=Path, help="MCAP recording")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--gaps", type=int, default=3, help="largest gaps shown per channel")
    parser.add_argument(
        "--width", type=int, default=160, help="clip metadata values to this width (0: never)"
    )
    parser.add_argument(
        "--recover",
        action="store_true",
        help="rewrite the readable part of an unfinished recording as an indexed file (see -o)",
    )
    parser.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        help="with --recover: output file (default FILE.recovered.mcap)",
    )
    parser.set_defaults(run=run_inspect)


def run_inspect(args: argparse.Namespace) -> int:
    from services.recorder.inspect_mcap import inspect_file
    from services.recorder.recovery import recover

    if not args.file.exists():
        raise FileNotFoundError(f"{args.file} does not exist")
    if args.recover:
        output = args.output or args.file.with_suffix(".recovered.mcap")
        report = recover(args.file, output)
        print(report.describe(), flush=True)
        print(inspect_file(output, as_json=args.json, gaps=args.gaps, width=args.width))
        return 0
    print(inspect_file(args.file, as_json=args.json, gaps=args.gaps, width=args.width))
    return 0
