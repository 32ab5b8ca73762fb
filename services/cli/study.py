"""`pleura study` (run an experiment on the lockstep clock) and `pleura report RESULTS_DIR`."""

from __future__ import annotations

import argparse
from datetime import datetime
from pathlib import Path

from services.study.trial_run import LOCKSTEP_LOOKAHEAD, LOCKSTEP_QUANTUM


def register(subparsers: argparse._SubParsersAction) -> None:
    study = subparsers.add_parser(
        "study", help="run a baseline-vs-VF study of simulated patients, then report"
    )
    study.add_argument("--patients", type=int, default=6, help="how many (study-p1 ...)")
    study.add_argument(
        "--patient-names", default=None, help="explicit names instead (e.g. default)"
    )
    study.add_argument("--points", default="all", help="all, a count, or names (R2,R4,L2,L4)")
    study.add_argument("--conditions", default="baseline,vf")
    study.add_argument("--profiles", default="naive,expert")
    study.add_argument("--seeds", default="1", help="operator seeds, comma-separated")
    study.add_argument("--rib-offset-mm", type=float, default=0.0, help="model error: ribs shifted")
    study.add_argument(
        "--lambda", dest="tube_lambda", type=float, default=None, help="model error: tube λ"
    )
    study.add_argument(
        "--delay",
        default=None,
        help="injected one-way delay of the leader's commands, in simulated time, e.g. 50ms "
        "(on top of the lockstep lookahead)",
    )
    study.add_argument(
        "--lockstep-quantum",
        type=int,
        default=LOCKSTEP_QUANTUM,
        metavar="CYCLES",
        help=f"cycles per lockstep hand-off (default {LOCKSTEP_QUANTUM}; docs/study.md)",
    )
    study.add_argument(
        "--lockstep-lookahead",
        type=int,
        default=LOCKSTEP_LOOKAHEAD,
        metavar="CYCLES",
        help="cycles (ms) the leader's commands take to reach the simulated robot, at least "
        f"the quantum (default {LOCKSTEP_LOOKAHEAD})",
    )
    study.add_argument("--budget", type=float, default=120.0, help="seconds per point")
    study.add_argument("--jobs", type=int, default=1, help="trials in parallel")
    study.add_argument("--out", type=Path, default=None, help="default runs/study-DATE")
    study.add_argument(
        "--resume",
        action="store_true",
        help="keep the trials an interrupted run of the same study in --out finished",
    )
    study.add_argument("--subjects-root", type=Path, default=Path("runs"))
    study.set_defaults(run=run_study)

    report = subparsers.add_parser("report", help="tables, statistics, figures of a study")
    report.add_argument("results", type=Path, help="a `pleura study` output folder")
    report.add_argument("--no-trial-figures", action="store_true", help="skip the MCAP figures")
    report.set_defaults(run=run_report)


def run_study(args: argparse.Namespace) -> int:
    from services.exam.points import parse_points
    from services.study.design import StudyDesign, patient_names
    from services.study.report import regenerate
    from services.study.resume import overwrite_warning
    from services.study.study_run import run_study as run

    if args.delay:
        from services.site.network_options import parse_duration_ms

        parse_duration_ms(args.delay, "--delay")  # a clear error before any trial starts
    if not 1 <= args.lockstep_quantum <= args.lockstep_lookahead:
        raise ValueError(
            f"--lockstep-quantum {args.lockstep_quantum} must be at least 1 and at most "
            f"--lockstep-lookahead {args.lockstep_lookahead}"
        )
    names = (
        tuple(n.strip() for n in args.patient_names.split(",") if n.strip())
        if args.patient_names
        else patient_names(args.patients)
    )
    design = StudyDesign(
        patients=names,
        conditions=tuple(c.strip() for c in args.conditions.split(",") if c.strip()),
        profiles=tuple(p.strip() for p in args.profiles.split(",") if p.strip()),
        seeds=tuple(int(s) for s in args.seeds.split(",") if s.strip()),
        points=parse_points(args.points),
        rib_offset_mm=args.rib_offset_mm,
        tube_lambda=args.tube_lambda,
        delay=args.delay,
        extra={
            "budget_s": args.budget,
            "lockstep_quantum": args.lockstep_quantum,
            "lockstep_lookahead": args.lockstep_lookahead,
        },
    )
    if args.resume and args.out is None:
        raise ValueError("--resume needs the --out folder of the study to resume")
    out = args.out or Path("runs") / f"study-{datetime.now():%Y%m%d-%H%M%S}"
    trials = design.trials()
    print(f"pleura study: {len(trials)} trials, {args.jobs} at a time, writing {out}/", flush=True)
    warning = overwrite_warning(out, args.resume)
    if warning:
        print(f"  warning: {warning}", flush=True)
    timing = run(
        design, out, args.subjects_root, jobs=args.jobs, budget_s=args.budget, resume=args.resume
    )
    regenerate(out)
    print((out / "report.md").read_text())
    return 0 if timing["trials_failed"] == 0 else 1


def run_report(args: argparse.Namespace) -> int:
    from services.study.report import regenerate

    if not (args.results / "results.csv").exists():
        raise FileNotFoundError(f"{args.results}: no results.csv (not a study folder)")
    regenerate(args.results, trial_figures=not args.no_trial_figures)
    print((args.results / "report.md").read_text())
    return 0
