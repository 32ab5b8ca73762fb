"""The recorder's pure parts: queue accounting, epoch rewriting, QoS per key, chunk policy,
metadata updates, and reading files cut at any byte."""

from __future__ import annotations

import time

import ormsgpack
import pytest

from schemas import FollowerState, LeaderCommand, SiteSettings, encode, encoding_for
from services.recorder.epoch_rewrite import EpochRewriter
from services.recorder.mcap_sink import McapSink
from services.recorder.recovery import ReadState, read_records
from services.recorder.run_metadata import SITE_SETTINGS, RunMetadata
from services.recorder.sample_queue import RawSample, SampleQueue
from services.site.qos import StreamKind, stream_kind
from services.site.sequence_tracker import SequenceTracker


def _cmd(seq: int, epoch: int = 11) -> bytes:
    return encode(LeaderCommand(epoch=epoch, seq=seq, send_time_ns=seq * 1000,
                                position=(0.0, 0.0, 0.3), orientation=(1.0, 0.0, 0.0, 0.0)))


def test_full_queue_is_counted_and_depth_kept():
    q = SampleQueue(3)
    results = [q.offer(RawSample("k", "", b"x", i, True)) for i in range(5)]
    assert results == [True, True, True, False, False]
    assert (q.dropped, q.depth_max) == (2, 3)
    assert q.get_nowait().recv_ns == 0


def test_pass_zero_keeps_bytes_and_later_passes_get_consistent_new_epochs():
    rw = EpochRewriter(salt=1)
    payload = _cmd(1)
    assert rw.rewrite(0, payload) is payload
    one = ormsgpack.unpackb(rw.rewrite(1, payload))
    two = ormsgpack.unpackb(rw.rewrite(2, payload))
    original = ormsgpack.unpackb(payload)
    assert len({original["epoch"], one["epoch"], two["epoch"]}) == 3
    assert ormsgpack.unpackb(rw.rewrite(1, _cmd(2)))["epoch"] == one["epoch"]
    assert {k: v for k, v in one.items() if k != "epoch"} == {
        k: v for k, v in original.items() if k != "epoch"}
    state = encode(FollowerState(
        epoch=5, seq=1, send_time_ns=1, echo_epoch=11, echo_seq=1, q=[0.0] * 7, dq=[0.0] * 7,
        tau=[0.0] * 7, tcp_position=(0, 0, 0), tcp_orientation=(1, 0, 0, 0),
        wrench=(0,) * 6, reference_position=(0, 0, 0), reference_orientation=(1, 0, 0, 0),
        constrained_position=(0, 0, 0), constrained_orientation=(1, 0, 0, 0)))
    echoed = ormsgpack.unpackb(rw.rewrite(1, state))
    assert echoed["echo_epoch"] == one["epoch"]  # the echo follows its stream's new epoch


def test_a_loop_without_new_epochs_would_look_like_reordering():
    passes = [[_cmd(s) for s in range(1, 6)] for _ in range(2)]
    plain, rewritten = SequenceTracker(), SequenceTracker()
    rw = EpochRewriter(salt=2)
    for index, payloads in enumerate(passes):
        for p in payloads:
            m = ormsgpack.unpackb(p)
            plain.check(m["epoch"], m["seq"])
            r = ormsgpack.unpackb(rw.rewrite(index, p))
            rewritten.check(r["epoch"], r["seq"])
    assert plain.reordered > 0 or plain.duplicates > 0
    assert (rewritten.reordered, rewritten.duplicates, rewritten.new_epochs) == (0, 0, 2)


@pytest.mark.parametrize(
    ("key", "kind"),
    [
        ("pleura/s/leader/cmd", StreamKind.CONTROL),
        ("pleura/s/follower/state", StreamKind.CONTROL),
        ("pleura/s/clock/tick", StreamKind.CONTROL),
        ("pleura/s/exam/events", StreamKind.EVENT),
        ("pleura/s/settings/leader", StreamKind.EVENT),
        ("pleura/s/net/leader/settings", StreamKind.EVENT),
        ("pleura/s/follower/us", StreamKind.BULK),
        ("pleura/s/anatomy/model", StreamKind.BULK),
        ("pleura/s/net/leader/stats", StreamKind.TELEMETRY),
    ],
)
def test_replay_qos_follows_the_live_stream_kind(key, kind):
    assert stream_kind(key) is kind


def test_chunks_close_by_size_and_by_age(tmp_path):
    sink = McapSink(tmp_path / "a.mcap", chunk_size=4000, chunk_interval_s=0.5)
    enc = encoding_for(LeaderCommand)
    for i in range(1, 40):
        sink.write("pleura/s/leader/cmd", enc, _cmd(i), i, i)
    assert sink.chunks >= 2  # by size
    on_disk = sink.bytes_written
    sink.write("pleura/s/leader/cmd", enc, _cmd(40), 40, 40)
    sink.close_chunk_if_old(time.monotonic_ns())
    assert sink.bytes_written == on_disk  # young chunk stays open
    sink.close_chunk_if_old(time.monotonic_ns() + 10**9)
    assert sink.bytes_written > on_disk  # old chunk is on disk now
    sink.write("pleura/x", "text/plain", b"hello", 41, 41)  # not ours: no schema, kept raw
    sink.finish()
    state = ReadState()
    records = list(read_records(tmp_path / "a.mcap", state))
    assert state.finished and state.messages == 41
    raw = next(r for r in records if getattr(r, "topic", None) == "pleura/x")
    assert (raw.schema_id, raw.message_encoding) == (0, "text/plain")


def test_a_file_cut_anywhere_reads_a_clean_prefix(tmp_path):
    path = tmp_path / "b.mcap"
    sink = McapSink(path, chunk_size=2000)
    sink.add_metadata("pleura.recording", {"session": "s"})
    for i in range(1, 200):
        sink.write("pleura/s/leader/cmd", encoding_for(LeaderCommand), _cmd(i), i, i)
    sink.finish()
    data = path.read_bytes()
    counts = []
    for cut in range(0, len(data), max(1, len(data) // 60)):
        part = tmp_path / "cut.mcap"
        part.write_bytes(data[:cut])
        state = ReadState()
        seqs = [ormsgpack.unpackb(r.data)["seq"] for r in read_records(part, state)
                if hasattr(r, "data") and hasattr(r, "publish_time")]
        assert seqs == list(range(1, len(seqs) + 1))
        assert not state.finished
        counts.append(len(seqs))
    assert counts == sorted(counts) and counts[-1] > 150


def test_metadata_follows_the_latest_settings_and_ignores_repeats():
    meta = RunMetadata(keys=["pleura/**"], session="s")
    key = "pleura/s/settings/leader"

    def fields(gain: float, seq: int) -> dict:
        return ormsgpack.unpackb(encode(SiteSettings(
            epoch=1, seq=seq, send_time_ns=seq, site="leader", session="s",
            software_version="0", seed=3, parameters={"gain": gain})))

    first = meta.on_sample(key, fields(1.0, 1))
    assert any(name == SITE_SETTINGS for name, _ in first)
    assert meta.on_sample(key, fields(1.0, 2)) == []  # same content, new seq: nothing new
    assert '"gain": 2.0' in dict(meta.on_sample(key, fields(2.0, 3)))[SITE_SETTINGS]["s/leader"]
    assert meta.seeds["s/leader"] == "3"


def test_replay_of_an_unfinished_file_points_to_recovery(tmp_path):
    from services.recorder.replay import Replayer, ReplayOptions

    path = tmp_path / "c.mcap"
    sink = McapSink(path, chunk_size=500)
    for i in range(1, 20):
        sink.write("pleura/s/leader/cmd", encoding_for(LeaderCommand), _cmd(i), i, i)
    sink.finish()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[:-200])
    with pytest.raises(ValueError, match="--recover"):
        Replayer(ReplayOptions(path=cut)).run()
