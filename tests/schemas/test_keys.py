"""Every key expression comes from one place and maps back to its schema."""

from __future__ import annotations

import pytest

import schemas as s


def test_session_keys() -> None:
    k = s.SessionKeys("lab1")
    assert k.leader_cmd == "pleura/lab1/leader/cmd"
    assert k.follower_state == "pleura/lab1/follower/state"
    assert k.follower_vf == "pleura/lab1/follower/vf"
    assert k.follower_us == "pleura/lab1/follower/us"
    assert k.follower_camera(1) == "pleura/lab1/follower/camera/1"
    assert k.anatomy_model == "pleura/lab1/anatomy/model"
    assert k.exam_events == "pleura/lab1/exam/events"
    assert k.net_stats("leader") == "pleura/lab1/net/leader/stats"
    assert k.alive("follower") == "pleura/lab1/alive/follower"
    assert s.FIT == "pleura/anatomy/fit"


@pytest.mark.parametrize("bad", ["a/b", "*", "x$", "", "a b", "q?"])
def test_bad_names_are_refused(bad: str) -> None:
    with pytest.raises(ValueError, match="session"):
        s.SessionKeys(bad)


def test_expected_schema_and_remap() -> None:
    k = s.SessionKeys("lab1")
    assert s.expected_schema(k.leader_cmd) is s.LeaderCommand
    assert s.expected_schema(k.follower_state) is s.FollowerState
    assert s.expected_schema(k.net_stats("leader")) is s.LinkStatistics
    assert s.expected_schema(k.net_settings("leader")) is s.NetworkSettings
    assert s.expected_schema(k.settings("leader")) is s.SiteSettings
    assert s.expected_schema(k.clock_ack("leader")) is s.ClockAck
    assert s.expected_schema(s.FIT) is None
    assert s.remap_session(k.leader_cmd, "other") == "pleura/other/leader/cmd"
    assert s.remap_session(s.FIT, "other") == s.FIT
    assert s.session_of(k.exam_events) == "lab1"
