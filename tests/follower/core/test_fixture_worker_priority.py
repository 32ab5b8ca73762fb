"""The fixture builder never competes with the 1 kHz loops for a core."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest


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
