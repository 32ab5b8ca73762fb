"""The fixture builder and the recorder never compete with the 1 kHz loops for a core."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from services.cli import build_parser


def test_fixture_worker_leaves_the_loops_real_time_class() -> None:
    """Spawned from the follower's SCHED_FIFO thread, the worker would inherit that class; a
    build of seconds at the loop's priority starved the loop."""
    try:
        os.sched_getscheduler(0)
    except AttributeError:
        pytest.skip("no POSIX scheduling on this system")
    code = (
        "import os\n"
        "try:\n"
        "    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(20))\n"
        "except PermissionError:\n"
        "    print('no-permission'); raise SystemExit\n"
        "from services.follower.core.fixture_slot import background_priority\n"
        "background_priority()\n"
        "print(os.sched_getscheduler(0) == os.SCHED_OTHER, os.nice(0))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    if out.stdout.strip() == "no-permission":
        pytest.skip("SCHED_FIFO is not allowed here")
    assert out.stdout.split() == ["True", "10"]


def test_recorder_runs_below_the_sites_real_time_priority() -> None:
    parser = build_parser()
    record = parser.parse_args(["record", "--session", "s"])
    follower = parser.parse_args(["follower", "--session", "s"])
    assert 0 < record.rt_priority < follower.rt_priority


def test_ultrasound_is_real_time_only_on_the_lockstep_clock() -> None:
    from services.cli.ultrasound import rt_priority

    parser = build_parser()
    live = parser.parse_args(["us", "--session", "s"])
    lockstep = parser.parse_args(["us", "--session", "s", "--clock", "lockstep"])
    off = parser.parse_args(["us", "--session", "s", "--clock", "lockstep", "--rt-priority", "0"])
    assert rt_priority(live) is None  # live: niced, ordinary scheduling
    assert rt_priority(lockstep) == parser.parse_args(["follower", "--session", "s"]).rt_priority
    assert rt_priority(off) is None
