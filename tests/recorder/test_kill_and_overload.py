"""A recorder killed with SIGKILL leaves a file readable up to its last complete chunk, which
`pleura inspect --recover` turns into an indexed one; a full queue is counted, not silent."""

from __future__ import annotations

import json
import signal
import time

from mcap.reader import make_reader
from mcap.records import Channel, Message
from pleura_testing import wait_for

from schemas import LeaderCommand, SessionKeys, decode
from services.recorder.recovery import ReadState, read_records
from services.site.qos import StreamKind
from services.site.site import Site

from .support import (
    CliProcess,
    endpoint_args,
    free_port,
    hub,
    metadata,
    metadata_so_far,
    paced,
    run_cli,
    wait_alive,
)

SESSION = "kill1"
KEYS = SessionKeys(SESSION)


def _start_recorder(path, port, *extra: str) -> CliProcess:
    recorder = CliProcess("record", "-o", str(path), "--session", SESSION, *extra,
                          *endpoint_args(port), cwd=path.parent)
    recorder.wait_for_line("(ready)")
    return recorder


def test_sigkilled_recording_is_readable_and_recoverable(tmp_path):
    path = tmp_path / "killed.mcap"
    port = free_port()
    with Site("leader", SESSION, hub(port), seed=5, stats_period_s=0) as site:
        recorder = _start_recorder(path, port, "--chunk-interval", "0.2")
        try:
            wait_alive(site.session, KEYS.alive("recorder"))
            # EVENT QoS (BLOCK): no Zenoh drops on this shared machine, so any hole is the file's
            cmd = site.publisher(KEYS.leader_cmd, LeaderCommand, StreamKind.EVENT)
            sent_ns: list[int] = []

            def tick(i: int) -> None:
                m = cmd.publish(position=(0.0, 0.0, 0.3), orientation=(1.0, 0.0, 0.0, 0.0))
                sent_ns.append(m.send_time_ns)

            paced(1200, 1000.0, tick)
            recorder.proc.send_signal(signal.SIGKILL)
            killed_ns = time.monotonic_ns()
            recorder.kill()
        finally:
            recorder.kill()
    assert recorder.proc.returncode == -signal.SIGKILL

    state = ReadState()
    topics: dict[int, str] = {}
    messages = 0
    cmd_seqs: list[int] = []
    for record in read_records(path, state):
        if isinstance(record, Channel):
            topics[record.id] = record.topic
        elif isinstance(record, Message):
            messages += 1
            if topics[record.channel_id] == KEYS.leader_cmd:
                cmd_seqs.append(decode(record.data).seq)
    assert not state.finished  # no summary: it really was cut off
    assert state.chunks >= 3
    assert cmd_seqs == list(range(cmd_seqs[0], cmd_seqs[0] + len(cmd_seqs)))  # a clean prefix
    assert cmd_seqs[0] == 1
    last_sent = sent_ns[cmd_seqs[-1] - 1]
    assert killed_ns - last_sent < 1.0e9  # lost at most about one chunk interval (+ slack)

    result = run_cli("inspect", str(path), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "NOT FINISHED" in result.stdout and "--recover" in result.stdout

    fixed = tmp_path / "fixed.mcap"
    result = run_cli("inspect", "--recover", str(path), "-o", str(fixed), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "finished, indexed" in result.stdout
    with open(fixed, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == messages
        topics = {c.topic for c in summary.channels.values()}
        assert KEYS.leader_cmd in topics
    meta = metadata(fixed)
    assert meta["pleura.recording"]["session"] == SESSION
    assert json.loads(meta["pleura.site_settings"][f"{SESSION}/leader"])["seed"] == 5
    assert meta["pleura.recovery"]["was_finished"] == "False"


def test_a_full_queue_is_counted(tmp_path):
    path = tmp_path / "overloaded.mcap"
    port = free_port()
    with Site("leader", SESSION, hub(port), stats_period_s=0) as site:
        recorder = _start_recorder(path, port, "--keys", KEYS.leader_cmd,
                                   "--queue-size", "8", "--throttle-ms", "5")
        try:
            wait_alive(site.session, KEYS.alive("recorder"))
            cmd = site.publisher(KEYS.leader_cmd, LeaderCommand, StreamKind.EVENT)
            paced(400, 1000.0, lambda i: cmd.publish(position=(0.0, 0.0, 0.3),
                                                     orientation=(1.0, 0.0, 0.0, 0.0)))
            # A mark after the commands, on the same priority (EVENT): once the recorder has
            # taken it (its metadata record is in the file) it has taken all 400 before it.
            site.publish_settings(commands_sent=400)

            def marked() -> bool:
                settings = metadata_so_far(path).get("pleura.site_settings", {})
                ours = json.loads(settings.get(f"{SESSION}/leader", "{}"))
                return ours.get("parameters", {}).get("commands_sent") == 400

            assert wait_for(marked, 20.0, 0.05)
        finally:
            rc = recorder.stop(signal.SIGTERM)
    assert rc == 0  # SIGTERM stops it as cleanly as Ctrl-C
    summary = json.loads(recorder.lines[-1])
    assert summary["dropped"] > 200  # a 5 ms writer against a 1 ms stream
    assert summary["written"] + summary["dropped"] == 400
    assert summary["queue_max"] == 8
    meta = metadata(path)
    assert meta["pleura.summary"]["dropped"] == str(summary["dropped"])
    # --keys recorded only the commands, yet the run's metadata was still followed
    assert f"{SESSION}/leader" in meta["pleura.site_settings"]
    with open(path, "rb") as stream:
        topics = {c.topic for c in make_reader(stream).get_summary().channels.values()}
    assert topics == {KEYS.leader_cmd}
