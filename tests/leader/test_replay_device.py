"""A leader stream recorded by the recorder's MCAP writer, played back as a device."""

from __future__ import annotations

import math

import numpy as np
import pytest

from schemas import LeaderCommand, encode, encoding_for
from services.geometry import so3
from services.leader.leader_recording import read_leader_commands
from services.leader.replay_device import RecordedCommand, ReplayDevice
from services.recorder.mcap_sink import McapSink

MS = 1_000_000
KEY = "pleura/rec/leader/cmd"


def pose(i: int) -> tuple[tuple, tuple]:
    return (0.5 + 0.001 * i, 0.0, 0.4), so3.exp((0.0, 0.002 * i, 0.0))


def write(path, n=200, epoch=7, seq0=1, t0=10**9, sim=False, sink=None, finish=True):
    sink = sink or McapSink(path, chunk_size=4000)
    for i in range(n):
        p, q = pose(i)
        msg = LeaderCommand(
            epoch=epoch,
            seq=seq0 + i,
            send_time_ns=t0 + i * MS,
            position=p,
            orientation=q,
            engaged=i > 0,
            buttons=i % 3,
            sim_time_ns=i * MS if sim else None,
        )
        log_time = t0 + i * MS + 300_000
        sink.write(KEY, encoding_for(LeaderCommand), encode(msg), log_time, log_time)
        sink.write("pleura/rec/net/leader/stats", "text/plain", b"x", log_time, log_time)
    if finish:
        sink.finish()
    return sink


def test_the_recording_is_read_back_in_order_with_its_fields(tmp_path):
    write(tmp_path / "a.mcap")
    commands = read_leader_commands(tmp_path / "a.mcap")
    assert len(commands) == 200
    assert [c.t_ns for c in commands] == [10**9 + i * MS for i in range(200)]
    np.testing.assert_allclose(commands[17].position, pose(17)[0])
    assert (commands[0].engaged, commands[1].engaged, commands[5].buttons) == (False, True, 2)
    assert read_leader_commands(tmp_path / "a.mcap", session="rec")[3] == commands[3]
    with pytest.raises(ValueError):
        read_leader_commands(tmp_path / "a.mcap", session="other")


def test_sim_time_is_the_timebase_when_present_and_a_restart_plays_straight_on(tmp_path):
    sink = write(tmp_path / "b.mcap", n=50, sim=True, finish=False)
    write(tmp_path / "b.mcap", n=50, epoch=8, sim=True, t0=5 * 10**9, sink=sink)
    times = [c.t_ns for c in read_leader_commands(tmp_path / "b.mcap")]
    assert times[:50] == [i * MS for i in range(50)]
    assert times[50:] == [50 * MS + i * MS for i in range(50)]


def test_the_replay_plays_the_stream_by_its_timestamps_realigned_on_the_tcp(tmp_path):
    write(tmp_path / "c.mcap")
    device = ReplayDevice(read_leader_commands(tmp_path / "c.mcap"))
    assert not device.read(0).engaged  # not aligned yet: nothing to command
    tcp_p, tcp_q = (0.6, 0.1, 0.3), so3.exp((0.0, math.pi / 2, 0.0))
    device.align(tcp_p, tcp_q)
    start = 123 * MS
    first = device.read(start)
    np.testing.assert_allclose(first.position, tcp_p, atol=1e-12)
    assert so3.angle_between(first.orientation, tcp_q) < 2.8e-3
    played = [device.read(start + k * MS + MS // 2) for k in range(250)]
    xs = np.array([r.position[0] for r in played])
    np.testing.assert_allclose(xs[:200], 0.6 + 0.001 * np.arange(200), atol=1e-12)
    np.testing.assert_allclose(xs[200:], xs[199])  # the last pose is held
    assert device.finished
    turn = so3.log(so3.compose(played[100].orientation, so3.inverse(tcp_q)))
    np.testing.assert_allclose(turn, (0.0, 0.2, 0.0), atol=1e-9)
    assert [r.buttons for r in played[:4]] == [0, 1, 2, 0]


def test_absolute_replay_rate_and_loop():
    commands = [RecordedCommand(i * MS, pose(i)[0], pose(i)[1], True) for i in range(100)]
    device = ReplayDevice(commands, absolute=True, rate=2.0)
    device.align((9.0, 9.0, 9.0), so3.IDENTITY)
    device.read(0)
    np.testing.assert_allclose(device.read(10 * MS).position, pose(20)[0])
    looped = ReplayDevice(commands, absolute=True, loop=True)
    looped.align((0.0, 0.0, 0.0), so3.IDENTITY)
    looped.read(0)
    np.testing.assert_allclose(looped.read(105 * MS).position, pose(5)[0])
    with pytest.raises(ValueError):
        ReplayDevice([])
