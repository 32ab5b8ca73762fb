"""record -> inspect -> replay over real Zenoh sessions and `pleura` subprocesses.

One recording (module fixture) of a leader site publishing a 1 kHz command stream, events,
changing settings, network rules and an anatomy model, taken by a late-joining recorder
process; the tests then check the file, its metadata, `pleura inspect`, and replays.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import msgpack
import numpy as np
import pytest
from pleura_testing import wait_for

from schemas import (
    AnatomyModel,
    ExamEvent,
    LatencyRule,
    LeaderCommand,
    SessionKeys,
    decode,
    encode,
)
from services.recorder.mcap_sink import McapSink
from services.site.network_injector import NetworkInjector
from services.site.qos import StreamKind
from services.site.site import Site

from .support import (
    CliProcess,
    Collector,
    Got,
    endpoint_args,
    free_port,
    hub,
    metadata,
    paced,
    recorded,
    run_cli,
    wait_alive,
    written_so_far,
)

COLLECTOR = Path(__file__).with_name("collector.py")

SESSION = "rec1"
KEYS = SessionKeys(SESSION)
N_CMD = 1500
MODEL_ID = "sha256:5f1d0c0ffee"


def _model() -> AnatomyModel:
    tri = np.zeros((1, 3), dtype=np.float32)
    return AnatomyModel(
        epoch=9, seq=1, send_time_ns=time.monotonic_ns(), model_id=MODEL_ID, subject_id="s01",
        skin_vertices=np.eye(3, dtype=np.float32), skin_faces=np.array([[0, 1, 2]], np.int32),
        skin_face_normals=tri, rib_direction=tri,
    )


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("recording") / "run.mcap"
    port = free_port()
    rule = LatencyRule(key_expr=KEYS.follower_us, direction="in", delay_ms=25.0)
    site = Site(
        "leader", SESSION, hub(port), seed=42, parameters={"gain": 3.0, "shape": "eight"},
        injector=NetworkInjector([rule], seed=7), stats_period_s=0.5,
    )
    with site:
        model = _model()
        asked: list[int] = []

        def latest_model() -> AnatomyModel:
            asked.append(time.monotonic_ns())
            return model

        site.declare_latest(KEYS.anatomy_latest, latest_model)
        recorder = CliProcess(
            "record", "-o", str(path), "--session", SESSION, "--chunk-interval", "0.25",
            *endpoint_args(port), cwd=path.parent,
        )
        try:
            recorder.wait_for_line("(ready)")
            wait_alive(site.session, KEYS.alive("recorder"))
            # The recorder asks a site it sees for its settings, its network settings and
            # the anatomy model, in that order: once it has asked for the model, the three
            # answers are on their way.
            assert wait_for(lambda: bool(asked), 10.0)
            # EVENT QoS (congestion BLOCK): on this shared 2-core machine a live control
            # stream (DROP) can lose samples at the publisher, which is not under test here.
            cmd = site.publisher(KEYS.leader_cmd, LeaderCommand, StreamKind.EVENT)
            events = site.publisher(KEYS.exam_events, ExamEvent, StreamKind.EVENT)
            sent: list[bytes] = []

            def tick(i: int) -> None:
                message = cmd.publish(position=(0.1 * np.sin(i / 100), 0.0, 0.3),
                                      orientation=(1.0, 0.0, 0.0, 0.0), engaged=True)
                sent.append(encode(message))
                if i % 100 == 0:
                    events.publish(site=site.name, kind="point_started", detail=f"tick {i}")
                if i == N_CMD // 2:
                    site.publish_settings(gain=4.0)

            paced(N_CMD, 1000.0, tick)
            # the last command written (EVENT QoS: none lost), as its chunk closes
            assert wait_for(
                lambda: written_so_far(path, KEYS.leader_cmd)[-1:] == sent[-1:], 10.0, 0.05
            )
        finally:
            rc = recorder.stop()
        assert rc == 0, recorder.stderr_now()
    summary = json.loads(recorder.lines[-1])
    return {"path": path, "sent": sent, "summary": summary}


def test_every_sample_is_written_raw_with_its_times(recording):
    rows = recorded(recording["path"])
    cmd = [(data, t) for key, data, t in rows if key == KEYS.leader_cmd]
    assert [d for d, _ in cmd] == recording["sent"]  # same bytes, same order, none lost
    assert recording["summary"]["dropped"] == 0
    assert recording["summary"]["written"] == len(rows)
    keys = {key for key, _, _ in rows}
    assert {KEYS.exam_events, KEYS.settings("leader"), KEYS.net_stats("leader")} <= keys
    from mcap.reader import make_reader

    with open(recording["path"], "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes  # finished and indexed
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        channel = next(c for c in summary.channels.values() if c.topic == KEYS.leader_cmd)
        assert channel.message_encoding == "msgpack"
        schema = summary.schemas[channel.schema_id]
        assert schema.name == "pleura.LeaderCommand" and schema.encoding == "jsonschema"
        assert "position" in json.loads(schema.data)["properties"]
        for _, _, message in reader.iter_messages(topics=[KEYS.leader_cmd]):
            assert message.publish_time == decode(message.data).send_time_ns


def test_metadata_reproduces_the_run(recording):
    meta = metadata(recording["path"])
    run = meta["pleura.recording"]
    assert run["session"] == SESSION
    assert run["software_version"]
    assert "monotonic" in run["publish_time"]
    assert json.loads(meta["pleura.sites"][f"{SESSION}/leader"])["first_seen_ns"] > 0
    settings = json.loads(meta["pleura.site_settings"][f"{SESSION}/leader"])
    assert settings["seed"] == 42
    assert settings["parameters"] == {"gain": 4.0, "shape": "eight"}  # the latest received
    net = json.loads(meta["pleura.network_settings"][f"{SESSION}/leader"])
    assert net["seed"] == 7 and net["rules"][0]["delay_ms"] == 25.0
    assert meta["pleura.seeds"][f"{SESSION}/leader"] == "42"
    assert json.loads(meta["pleura.anatomy"][SESSION])["model_id"] == MODEL_ID
    assert meta["pleura.summary"]["dropped"] == "0"


def test_inspect_prints_channels_counts_rates_and_metadata(recording, tmp_path):
    result = run_cli("inspect", str(recording["path"]), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "finished, indexed" in out
    line = next(x for x in out.splitlines() if KEYS.leader_cmd in x)
    assert "pleura.LeaderCommand" in line and f" {N_CMD} " in line
    assert "pleura.site_settings" in out and MODEL_ID in out
    as_json = json.loads(run_cli("inspect", "--json", str(recording["path"]), cwd=tmp_path).stdout)
    channel = next(c for c in as_json["channels"] if c["key"] == KEYS.leader_cmd)
    assert channel["count"] == N_CMD
    assert 950 < channel["rate_hz"] < 1050
    assert 1.4 < as_json["duration_s"] < 10.0
    assert len(channel["gaps"]) == 3 and 1.0 <= channel["gaps"][0][0] < 200.0


def _interval_errors_ms(got, rows) -> np.ndarray:
    recv = np.array([g.recv_ns for g in got], dtype=np.int64)
    logged = np.array([t for _, _, t in rows], dtype=np.int64)
    return np.abs(np.diff(recv) - np.diff(logged)) / 1e6


def test_replay_reproduces_keys_bytes_and_timing(recording, tmp_path):
    """The receiver is a process of its own and, like the replay, real-time where the system
    allows it: on this shared 2-core machine normal-priority threads are late by ms."""
    port = free_port()
    rows = recorded(recording["path"])
    out = tmp_path / "got.msgpack"
    receiver = subprocess.Popen(
        [sys.executable, str(COLLECTOR), str(port), "pleura/**", str(out), "30", str(len(rows))],
        cwd=tmp_path, stdout=subprocess.PIPE, text=True,
    )
    try:
        assert receiver.stdout is not None and receiver.stdout.readline().strip() == "ready"
        replay = run_cli("replay", str(recording["path"]), "--wait-matching", "10",
                         "--congestion", "block", "--rt-priority", "20", *endpoint_args(port),
                         cwd=tmp_path)
        assert replay.returncode == 0, replay.stderr
        receiver.wait(timeout=20)  # it stops once it has got as many samples as were sent
    finally:
        if receiver.poll() is None:
            receiver.terminate()
            receiver.wait(timeout=20)
    got = [Got(k, bytes(p), t) for k, p, t in msgpack.unpackb(out.read_bytes())]
    report = json.loads(replay.stdout.strip().splitlines()[-1])
    assert report["published"] == len(rows) and report["passes"] == 1
    assert sorted((g.key, g.payload) for g in got) == sorted((k, d) for k, d, _ in rows)
    for key in {k for k, _, _ in rows}:  # per key: the recorded order, byte for byte
        assert [g.payload for g in got if g.key == key] == [d for k, d, _ in rows if k == key]
    cmd_got = [g for g in got if g.key == KEYS.leader_cmd]
    cmd_rows = [r for r in rows if r[0] == KEYS.leader_cmd]
    errors = _interval_errors_ms(cmd_got, cmd_rows)
    p99 = float(np.percentile(errors, 99))
    print(f"replay inter-message timing error p50 {np.median(errors):.3f} ms, p99 {p99:.3f} ms;"
          f" send lateness p99 {report['lateness_us_p99']:.0f} us")
    # The typical interval is kept to a small fraction of a millisecond; the tail is read at
    # p95, not p99: on this virtual machine a single hypervisor stall (milliseconds, at a
    # random moment in the receiver or the replay) spoils two intervals, and a couple of
    # them already reach the p99 of a few hundred.
    assert float(np.median(errors)) <= 0.2
    assert float(np.percentile(errors, 95)) <= 1.0


def _receiving_site(port: int) -> Site:
    return Site("follower", SESSION, hub(port), stats_period_s=0)


def test_looped_replay_is_accepted_with_a_new_epoch_per_pass(recording, tmp_path):
    rows = recorded(recording["path"])
    file_start = rows[0][2]
    cmd_times = [t for k, _, t in rows if k == KEYS.leader_cmd]
    start_s = (cmd_times[0] - file_start) / 1e9 + 0.2
    window = (file_start + int(start_s * 1e9), file_start + int(start_s * 1e9) + 500_000_000)
    expected = sum(1 for t in cmd_times if window[0] <= t < window[1])
    port = free_port()
    with _receiving_site(port) as site:
        sub = site.subscribe(KEYS.leader_cmd, LeaderCommand)
        replay = run_cli("replay", str(recording["path"]), "--loops", "3",
                         "--start", f"{start_s:.9f}", "--duration", "0.5",
                         "--keys", KEYS.leader_cmd, "--wait-matching", "10",
                         *endpoint_args(port), cwd=tmp_path)
        assert replay.returncode == 0, replay.stderr
        seq = sub.counters[KEYS.leader_cmd].sequence
        # Until the three passes are in (or known lost: the bounds below allow a few, and
        # a loss at the very end is waited for in vain, up to the timeout).
        wait_for(lambda: seq.received + seq.lost >= 3 * expected, 3.0)
        assert 450 < expected < 550
        # Live QoS (control stream: DROP) may lose a few samples on a loaded machine; what
        # must not happen is a pass looking like reordering or duplication.
        assert (seq.reordered, seq.duplicates) == (0, 0)
        assert seq.new_epochs == 3
        assert 0.95 * 3 * expected <= seq.received <= 3 * expected, replay.stdout
        assert seq.received + seq.lost <= 3 * expected
        passes = [r.message for r in sub.drain()]
        by_epoch: dict[int, list[int]] = {}
        for m in passes:
            by_epoch.setdefault(m.epoch, []).append(m.seq)
        assert len(by_epoch) == 3
        for seqs in by_epoch.values():  # each pass replays the same window, in order
            assert seqs == sorted(seqs) and len(seqs) >= 0.9 * expected


def test_true_reordering_in_one_epoch_is_detected(tmp_path):
    path = tmp_path / "reordered.mcap"
    sink = McapSink(path)
    from schemas import encoding_for

    t0 = time.time_ns()
    for i, seq in enumerate([1, 2, 3, 5, 4, 6, 7]):
        message = LeaderCommand(epoch=77, seq=seq, send_time_ns=1000 + seq,
                                position=(0.0, 0.0, 0.3), orientation=(1.0, 0.0, 0.0, 0.0))
        sink.write(KEYS.leader_cmd, encoding_for(LeaderCommand), encode(message),
                   t0 + i * 2_000_000, message.send_time_ns)
    sink.finish()
    port = free_port()
    with _receiving_site(port) as site:
        sub = site.subscribe(KEYS.leader_cmd, LeaderCommand)
        replay = run_cli("replay", str(path), "--wait-matching", "10", "--congestion", "block",
                         *endpoint_args(port), cwd=tmp_path)
        assert replay.returncode == 0, replay.stderr
        seq = sub.counters[KEYS.leader_cmd].sequence
        assert wait_for(lambda: seq.received == 7)
        assert seq.reordered == 1
        assert [r.message.seq for r in sub.drain()] == [1, 2, 3, 5, 6, 7]


def test_remap_session_drives_another_sessions_keys(recording, tmp_path):
    port = free_port()
    other = SessionKeys("other")
    from services.site.zenoh_config import open_session

    with open_session(hub(port)) as session:
        to_other = Collector(session, other.all)
        to_original = Collector(session, KEYS.all)
        replay = run_cli("replay", str(recording["path"]), "--remap-session", "other",
                         "--rate", "4", "--wait-matching", "10", "--congestion", "block",
                         *endpoint_args(port), cwd=tmp_path)
        assert replay.returncode == 0, replay.stderr

        def commands() -> int:
            return sum(1 for g in list(to_other.got) if g.key == other.leader_cmd)

        assert wait_for(lambda: commands() >= len(recording["sent"]))
    assert to_original.got == []
    cmd = [g.payload for g in to_other.got if g.key == other.leader_cmd]
    assert cmd == recording["sent"]
    assert {g.key.split("/")[1] for g in to_other.got} == {"other"}
