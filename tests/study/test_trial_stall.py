"""The trial's lockstep stall detector reads the follower's waiting warnings."""

from __future__ import annotations

from pathlib import Path

from services.study.trial_run import lockstep_stall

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
