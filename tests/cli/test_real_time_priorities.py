"""The recorder and the ultrasound never compete with the 1 kHz loops for a core: the real-time
priorities the verbs give them."""

from __future__ import annotations

from services.cli import build_parser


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
