"""A lockstep site's 1 kHz streams go out once per hand-off, as one sample per stream; every
receiver (a site, the ultrasound's ring, the recorder) still sees each message on its own.
A participant slower than the driver answers once per cycle of its own."""

from __future__ import annotations

import threading

import ormsgpack
import zenoh
from mcap.reader import make_reader
from pleura_testing import (
    observe_for,
    wait_alive,
    wait_declarations,
    wait_for,
    wait_subscribed,
)

import schemas as s
from schemas.batch import batch_encoding
from services.recorder.recorder import Recorder, RecorderOptions
from services.site.lockstep import LockstepDriver, LockstepParticipant
from services.site.rate_loop import FixedRateLoop
from services.site.sim_time_ring import SimTimeRing
from services.site.site import Site

POSE = {"position": (0.5, 0.0, 0.4), "orientation": (1.0, 0.0, 0.0, 0.0)}
MS = 1_000_000


def test_held_commands_go_out_at_the_hand_off_and_arrive_one_by_one(hub_and_peer, tmp_path):
    hub, peer = hub_and_peer
    raw: list[str] = []
    with (
        Site("follower", "lb", hub, stats_period_s=0) as rx,
        Site("leader", "lb", peer, clock=LockstepParticipant(), stats_period_s=0) as tx,
    ):
        rx.session.declare_subscriber(rx.keys.leader_cmd, lambda x: raw.append(str(x.encoding)))
        sub = rx.subscribe(rx.keys.leader_cmd, s.LeaderCommand)
        ring = SimTimeRing(rx.session, rx.keys.leader_cmd, s.LeaderCommand)
        recorder = Recorder(
            RecorderOptions(output=tmp_path / "lb.mcap", transport=peer, session="lb")
        ).start()
        assert wait_for(lambda: len(recorder.session.info.peers_zid()) > 0)
        assert wait_for(lambda: len(tx.session.info.peers_zid()) > 1)
        wait_declarations(rx.session, tx.session)  # the receiver's three subscribers
        wait_alive(tx.session, tx.keys.alive("recorder"))  # declared after its subscribers
        pub = tx.publisher(tx.keys.leader_cmd, s.LeaderCommand)
        for t in range(1, 6):
            pub.publish(**POSE, engaged=True, sim_time_ns=t * MS)
        observe_for(0.2)  # a window in which nothing may arrive: held until the hand-off
        assert raw == [] and sub.queued == 0
        tx.flush_held()
        assert wait_for(lambda: sub.queued == 5)
        assert raw == [batch_encoding(s.LeaderCommand)]  # five messages, one sample
        got = sub.drain()
        assert [r.message.seq for r in got] == [1, 2, 3, 4, 5]
        assert [r.message.sim_time_ns for r in got] == [t * MS for t in range(1, 6)]
        assert ring.at(3 * MS, timeout_s=2.0).seq == 3
        # a hand-off of one message sends it as it is
        pub.publish(**POSE, engaged=True, sim_time_ns=6 * MS)
        tx.flush_held()
        assert wait_for(lambda: len(raw) == 2)
        assert raw[1] == s.encoding_for(s.LeaderCommand)
        assert wait_for(lambda: sub.queued == 1) and sub.drain()[0].message.seq == 6
        # the site's last held messages go out when it closes
        pub.publish(**POSE, engaged=True, sim_time_ns=7 * MS)
        pub.publish(**POSE, engaged=True, sim_time_ns=8 * MS)
        recorded = recorder.received
    # the sender flushed as it closed; the recorder, still listening, gets those two
    assert wait_for(lambda: recorder.received >= recorded + 2)
    summary = recorder.stop()
    assert summary["dropped"] == 0
    with open(tmp_path / "lb.mcap", "rb") as f:
        records = [
            (ch.metadata["zenoh_encoding"], ormsgpack.unpackb(m.data), m.publish_time)
            for _, ch, m in make_reader(f).iter_messages(topics=["pleura/lb/leader/cmd"])
        ]
    assert [fields["seq"] for _, fields, _ in records] == [1, 2, 3, 4, 5, 6, 7, 8]
    assert {enc for enc, _, _ in records} == {s.encoding_for(s.LeaderCommand)}
    assert all(pt == fields["send_time_ns"] for _, fields, pt in records)


def test_a_malformed_batch_is_counted_and_the_stream_goes_on(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    with (
        Site("follower", "lm", hub, stats_period_s=0) as rx,
        Site("leader", "lm", peer, clock=LockstepParticipant(), stats_period_s=0) as tx,
    ):
        sub = rx.subscribe(rx.keys.leader_cmd, s.LeaderCommand)
        assert wait_for(lambda: len(tx.session.info.peers_zid()) > 0)
        assert wait_subscribed(tx.session, tx.keys.leader_cmd)
        encoding = zenoh.Encoding(batch_encoding(s.LeaderCommand))
        tx.session.put(tx.keys.leader_cmd, ormsgpack.packb([1, 2]), encoding=encoding)
        tx.session.put(tx.keys.leader_cmd, ormsgpack.packb([]), encoding=encoding)
        pub = tx.publisher(tx.keys.leader_cmd, s.LeaderCommand)
        pub.publish(**POSE, engaged=True, sim_time_ns=MS)
        pub.publish(**POSE, engaged=True, sim_time_ns=2 * MS)
        tx.flush_held()
        assert wait_for(lambda: sub.queued == 2)
        assert sub.counters[rx.keys.leader_cmd].invalid["malformed"] == 2


def test_a_slow_participant_answers_once_per_cycle_of_its_own(hub_and_peer) -> None:
    """A 25 Hz participant under a 1 kHz driver (quantum 5) acknowledges up to the cycle
    before its next deadline: one ack per 40 ms frame, not one per 5 ms tick, and the
    driver is still never let past what it has heard."""
    hub, peer = hub_and_peer
    driver = LockstepDriver(["slow"], period_ns=MS, quantum=5, lookahead=10)
    participant = LockstepParticipant()
    acks: list[int] = []
    frames: list[int] = []
    with (
        Site("follower", "lp", hub, clock=driver, stats_period_s=0) as fs,
        Site("slow", "lp", peer, clock=participant, stats_period_s=0) as ps,
    ):
        driver.attach(fs)
        fs.subscribe(
            fs.keys.clock_ack("slow"), s.ClockAck, lambda r: acks.append(r.message.sim_time_ns)
        )
        participant.attach(ps)
        assert wait_for(lambda: len(fs.session.info.peers_zid()) > 0)
        slow = FixedRateLoop(40 * MS, participant)
        behind: list[int] = []

        def frame(k: int, deadline: int) -> None:
            frames.append(deadline)
            behind.append(driver.now_ns() - deadline)  # the driver waits for this frame

        thread = threading.Thread(target=slow.run, args=(frame,), kwargs={"max_cycles": 10})
        thread.start()
        # 405 cycles: the last frame's early ack (399 ms) lets the driver that far
        FixedRateLoop(MS, driver).run(lambda k, d: None, max_cycles=405)
        thread.join(5)  # the tick of 400 ms lets the last frame run
        driver.stop()
        participant.stop()
    assert frames == [40 * MS * (i + 1) for i in range(10)]
    # The hand-off waits each side reports: the driver waited for the frames, the slow
    # participant mostly for ticks (it has nothing to do between its frames).
    assert driver.report().startswith(f"lockstep: {driver.ticks} ticks; waited ")
    assert driver.ticks == 81 and driver.waits.handoff_s > 0
    assert participant.report().startswith(f"lockstep: {participant.acks} acks; waited ")
    assert participant.acks == len(acks) and participant.waits.handoff_s > 0
    assert max(behind) <= 10 * MS  # never more than the lookahead ahead of a frame
    steady = [a for a in acks if a >= 40 * MS]
    assert len(steady) <= 12  # about one per frame (80 ticks over those 400 ms)
    assert all(a % (40 * MS) == 39 * MS for a in steady if a < 400 * MS)
