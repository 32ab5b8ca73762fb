"""The trial's lockstep stall detector reads the follower's waiting warnings."""

from __future__ import annotations

from pathlib import Path

from services.study.trial_run import LOCKSTEP_RT_PRIORITY, lockstep_stall, trial_rt_priority

LINE = (
    "2026-12-13 17:39:04,464 pleura.lockstep WARNING lockstep waiting for ['leader'] at t={} ns\n"
)


def test_a_driver_stuck_past_start_up_is_a_stall(tmp_path: Path):
    log = tmp_path / "follower.log"
    log.write_text(LINE.format(0) * 20 + LINE.format(6978000000) * 8)
    assert lockstep_stall(log) == 6978000000


def test_start_up_waits_and_moving_time_are_not(tmp_path: Path):
    log = tmp_path / "follower.log"
    log.write_text(LINE.format(0) * 20)
    assert lockstep_stall(log) is None
    log.write_text("".join(LINE.format(t * 1000000) for t in range(1, 12)))
    assert lockstep_stall(log) is None
    assert lockstep_stall(tmp_path / "absent.log") is None


def test_trials_run_real_time_only_with_two_cores_each():
    assert trial_rt_priority(1, cpus=2) == LOCKSTEP_RT_PRIORITY
    assert trial_rt_priority(2, cpus=4) == LOCKSTEP_RT_PRIORITY
    assert trial_rt_priority(2, cpus=2) == 0  # trials would share the cores
    assert trial_rt_priority(1, cpus=1) == 0
