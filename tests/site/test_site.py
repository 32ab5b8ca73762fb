"""Two real sites over loopback Zenoh: delivery, validation, sequence checks, late joiners."""

from __future__ import annotations

import gc
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import ormsgpack
import pytest
import zenoh
from pleura_testing import observe_for, paced, wait_for, wait_queryable, wait_subscribed
from pydantic import ValidationError

import schemas as s
from schemas.codec import to_dict
from schemas.fast_decoder import fast_decoder
from schemas.wire_map import REQUIRED, blank_map
from services.site.publisher import VALIDATE_SEND
from services.site.site import Site

POSE = {"position": (0.5, 0.0, 0.4), "orientation": (1.0, 0.0, 0.0, 0.0)}


def _connected(a: Site, b: Site) -> bool:
    return wait_for(lambda: len(a.session.info.peers_zid()) > 0, 5.0)


@contextmanager
def _command_link(hub_and_peer) -> Iterator[tuple[Site, object]]:
    """A follower subscribed to leader commands and a leader connected to it."""
    hub, peer = hub_and_peer
    with (
        Site("follower", "t", hub, stats_period_s=0) as f,
        Site("leader", "t", peer, stats_period_s=0) as ld,
    ):
        sub = f.subscribe(f.keys.leader_cmd, s.LeaderCommand)
        assert _connected(f, ld)
        assert wait_subscribed(ld.session, ld.keys.leader_cmd)  # the follower's, now known
        yield ld, sub


def test_messages_flow_with_stamps(hub_and_peer) -> None:
    with _command_link(hub_and_peer) as (ld, sub):
        pub = ld.publisher(ld.keys.leader_cmd, s.LeaderCommand)
        assert pub.matched
        before = time.monotonic_ns()
        paced(50, 1000.0, lambda _: pub.publish(**POSE, engaged=True))  # the stream's rate
        assert wait_for(lambda: sub.queued == 50)
        got = sub.drain()
        assert [r.message.seq for r in got] == list(range(1, 51))
        assert {r.message.epoch for r in got} == {ld.epoch}
        assert all(r.message.send_time_ns >= before for r in got)
        assert got[0].verdict.name == "NEW_EPOCH" and got[1].verdict.name == "IN_ORDER"
        assert all(r.recv_ns >= r.message.send_time_ns for r in got)  # same machine, same clock


def test_bad_payloads_are_counted_by_reason_and_the_site_keeps_serving(hub_and_peer) -> None:
    with _command_link(hub_and_peer) as (ld, sub):
        key = ld.keys.leader_cmd
        good = to_dict(s.LeaderCommand(epoch=9, seq=1, send_time_ns=1, **POSE))

        def variant(**change):
            fields = dict(good)
            fields.update(change)
            return ormsgpack.packb({k: v for k, v in fields.items() if v is not ...})

        bad = {
            "malformed": b"\xc1 nope",
            "unknown_schema": variant(_schema="pleura.Nope"),
            "newer_major_version": variant(_v="9.0"),
            "missing_field": variant(position=...),
            "wrong_type": variant(engaged="sure"),
            "wrong_shape": variant(position=[1.0, 2.0]),
            "non_finite": variant(orientation=[float("nan"), 0.0, 0.0, 1.0]),
            "unexpected_schema": s.encode(s.EStop(epoch=1, seq=1, send_time_ns=1, engaged=True)),
        }
        for payload in bad.values():
            ld.session.put(key, payload)
        ld.session.put(key, ormsgpack.packb(good))
        assert wait_for(lambda: sub.queued == 1)
        counters = sub.counters[key]
        assert wait_for(lambda: sum(counters.invalid.values()) == len(bad))
        assert dict(counters.invalid) == {reason: 1 for reason in bad}
        assert sub.drain()[0].message.epoch == 9


def test_new_epoch_accepted_true_reordering_dropped(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    with Site("follower", "t", hub, stats_period_s=0) as f:
        sub = f.subscribe(f.keys.leader_cmd, s.LeaderCommand)
        with Site("leader", "t", peer, stats_period_s=0) as ld:
            assert _connected(f, ld)
            key = ld.keys.leader_cmd
            assert wait_subscribed(ld.session, key)
            put = ld.session.put

            def cmd(epoch: int, seq: int) -> bytes:
                return s.encode(s.LeaderCommand(epoch=epoch, seq=seq, send_time_ns=seq, **POSE))

            for seq in (1, 2, 3, 5, 4, 5, 6):  # gap at 4, then 4 late (reordered), 5 repeated
                put(key, cmd(100, seq))
            for seq in (1, 2):  # a restarted sender: new epoch, seq starts again
                put(key, cmd(200, seq))
            assert wait_for(
                lambda: sub.counters.get(key) and sub.counters[key].sequence.received == 9
            )
        got = [(r.message.epoch, r.message.seq) for r in sub.drain()]
        assert got == [(100, 1), (100, 2), (100, 3), (100, 5), (100, 6), (200, 1), (200, 2)]
        seq = sub.counters[key].sequence
        assert (seq.reordered, seq.duplicates, seq.lost, seq.new_epochs) == (1, 1, 1, 2)


def test_restarted_site_is_a_new_epoch(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    with Site("follower", "t", hub, stats_period_s=0) as f:
        sub = f.subscribe(f.keys.leader_cmd, s.LeaderCommand)
        epochs = []
        for _ in range(2):
            with Site("leader", "t", peer, stats_period_s=0) as ld:
                assert _connected(f, ld)
                pub = ld.publisher(ld.keys.leader_cmd, s.LeaderCommand)
                assert wait_for(lambda pub=pub: pub.matched)
                for _ in range(5):
                    pub.publish(**POSE)
                epochs.append(ld.epoch)
                assert wait_for(lambda: sub.queued >= 5 * len(epochs))
        got = sub.drain()
        assert len(got) == 10 and epochs[0] != epochs[1]
        assert [r.verdict.name for r in got].count("NEW_EPOCH") == 2
        assert sub.counters[f.keys.leader_cmd].sequence.reordered == 0


def test_late_joiner_gets_settings_liveliness_and_statistics(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    with Site(
        "follower", "t", hub, seed=7, parameters={"rate_hz": 1000.0}, stats_period_s=0.2
    ) as f:
        f.subscribe(f.keys.leader_cmd, s.LeaderCommand)
        with Site("leader", "t", peer, stats_period_s=0) as ld:  # joins after the settings
            assert _connected(f, ld)
            stats = ld.subscribe(ld.keys.net_stats("follower"), s.LinkStatistics)
            assert wait_queryable(ld.session, ld.keys.settings_latest("follower"))
            settings = ld.query_latest(ld.keys.settings_latest("follower"), s.SiteSettings)
            assert settings is not None
            assert settings.seed == 7 and settings.parameters == {"rate_hz": 1000.0}
            assert settings.session == "t" and settings.site == "follower"
            alive = [
                str(r.ok.key_expr) for r in ld.session.liveliness().get("pleura/t/alive/*") if r.ok
            ]
            assert "pleura/t/alive/follower" in alive
            assert wait_for(lambda: stats.queued >= 2, 3.0)
            assert stats.drain()[-1].message.site == "follower"


def test_network_settings_queryable_reads_and_sets(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    with (
        Site("follower", "t", hub, stats_period_s=0) as f,
        Site("leader", "t", peer, stats_period_s=0) as ld,
    ):
        assert _connected(f, ld)
        assert wait_queryable(ld.session, f.keys.net_control("follower"))
        replies = list(ld.session.get(f.keys.net_control("follower"), timeout=2.0))
        current = s.decode(replies[0].ok.payload.to_bytes(), s.NetworkSettings)
        assert current.rules == []
        rule = s.LatencyRule(key_expr="pleura/t/leader/cmd", delay_ms=0.0)
        request = s.NetworkSettings(epoch=1, seq=1, send_time_ns=1, site="follower", rules=[rule])
        replies = list(
            ld.session.get(f.keys.net_control("follower"), payload=s.encode(request), timeout=2.0)
        )
        assert s.decode(replies[0].ok.payload.to_bytes(), s.NetworkSettings).rules == [rule]
        assert f.injector.rules == [rule]
        replies = list(
            ld.session.get(
                f.keys.net_control("follower"), payload=b'[{"delay_ms": -3}]', timeout=2.0
            )
        )
        assert (
            replies[0].err is not None
            and "bad network settings" in replies[0].err.payload.to_string()
        )
        assert f.injector.rules == [rule]


def test_zenoh_encoding_names_the_schema(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    seen: list[str] = []
    with (
        Site("follower", "t", hub, stats_period_s=0) as f,
        Site("leader", "t", peer, stats_period_s=0) as ld,
    ):
        f.session.declare_subscriber(
            f.keys.leader_cmd, lambda sample: seen.append(str(sample.encoding))
        )
        assert _connected(f, ld)
        pub = ld.publisher(ld.keys.leader_cmd, s.LeaderCommand)
        assert wait_for(lambda: pub.matched)
        pub.publish(**POSE)
        assert wait_for(lambda: bool(seen))
    assert seen[0] == s.encoding_for(s.LeaderCommand)
    assert isinstance(zenoh.Encoding(seen[0]), zenoh.Encoding)


def test_deferred_subscription_decodes_on_the_polling_thread(hub_and_peer) -> None:
    import threading

    hub, peer = hub_and_peer
    with (
        Site("follower", "t", hub, stats_period_s=0) as f,
        Site("leader", "t", peer, stats_period_s=0) as ld,
    ):
        threads: list[str] = []
        sub = f.subscribe(
            f.keys.leader_cmd,
            s.LeaderCommand,
            lambda r: threads.append(threading.current_thread().name),
            deferred=True,
        )
        small = f.subscribe(f.keys.leader_cmd, s.LeaderCommand, deferred=True, maxlen=8)
        assert sub.deferred
        assert _connected(f, ld)
        pub = ld.publisher(ld.keys.leader_cmd, s.LeaderCommand)
        assert wait_for(lambda: pub.matched)
        before = time.monotonic_ns()
        for _ in range(20):
            pub.publish(**POSE, engaged=True)
        ld.session.put(ld.keys.leader_cmd, b"\xc1 nope")
        assert wait_for(lambda: sub.unpolled == 21)
        observe_for(0.05)  # a window in which nothing may decode them but a poll
        assert threads == [] and sub.latest() is not None  # nothing ran until polled
        polled_at = time.monotonic_ns()
        assert threads == [threading.current_thread().name] * 20
        received = sub.latest()
        assert received is not None and received.message.seq == 20
        # the arrival time is the delivery thread's, not the poll's
        assert before <= received.recv_ns < polled_at - 40_000_000
        assert dict(sub.counters[f.keys.leader_cmd].invalid) == {"malformed": 1}
        # unpolled samples beyond maxlen: the oldest go, and are counted
        assert small.overflowed == 21 - 8
        assert [r.message.seq for r in small.drain()] == list(range(14, 21))


def test_lockstep_subscription_is_never_deferred(hub_and_peer) -> None:
    from services.site.clock import LockstepClock

    hub, _ = hub_and_peer
    with Site("follower", "t", hub, stats_period_s=0, clock=LockstepClock()) as f:
        sub = f.subscribe(f.keys.leader_cmd, s.LeaderCommand, deferred=True)
        assert not sub.deferred  # lockstep waits for delivery before the loop may run


def test_lockstep_refuses_network_rules_on_sent_samples() -> None:
    import pytest

    from schemas.link_statistics import LatencyRule
    from services.site.network_injector import NetworkInjector

    out = LatencyRule(key_expr="pleura/t/**", direction="out", delay_ms=5.0)
    site = Site("leader", "t", injector=NetworkInjector([out]), stats_period_s=0)
    with pytest.raises(ValueError, match="sent samples"):
        site.enable_sim_hold(None, 0)
    assert site.sim_hold is None
    site.injector.set_rules([out.model_copy(update={"direction": "in"})])
    assert site.enable_sim_hold(None, 0) is site.sim_hold  # received samples: simulated
    with pytest.raises(ValueError, match="sent samples"):
        site.check_rules_for_clock([out])  # what `pleura net set` is checked against
    site.injector.close()


def test_an_open_site_has_frozen_its_heap_unless_told_not_to(hub_and_peer) -> None:
    """A site without a loop (a recorder, a receiver of delayed samples) must not stall in
    a full collection of its start-up heap: opening it freezes what exists by then."""
    hub, _peer = hub_and_peer
    start_up = [[i] for i in range(5000)]  # long-lived, tracked objects allocated before open
    before = gc.get_freeze_count()
    with Site("follower", "t", hub, stats_period_s=0, freeze_gc=False):
        assert gc.get_freeze_count() <= before  # (frozen objects still die by refcount)
    with Site("follower", "t", hub, stats_period_s=0):
        assert gc.get_freeze_count() >= before + len(start_up)
    assert start_up[-1] == [4999]


def test_the_unvalidated_send_path_packs_plain_values_and_numpy_ones(hub_and_peer) -> None:
    """`send_fields` without send-side validation (as sites run outside the tests) packs
    plain values without numpy support, and switches a stream to it on its first numpy
    value; a required field left unset is refused at the sender, with no gap in seq."""
    with _command_link(hub_and_peer) as (ld, sub):
        pub = ld.publisher(ld.keys.leader_cmd, s.LeaderCommand)

        def command(**values) -> dict:
            fields = pub.fields()
            fields.update(values)
            return fields

        pub.send_fields(command(**POSE, engaged=True), validate=False)
        assert not pub.packs_numpy
        with pytest.raises(ValueError, match=r"LeaderCommand on .*: orientation not set"):
            pub.send_fields(command(position=POSE["position"]), validate=False)
        fields = command(position=np.array([0.1, 0.2, 0.3]), orientation=POSE["orientation"])
        pub.send_fields(fields, validate=False)
        assert pub.packs_numpy
        pub.send_fields(command(**POSE, buttons=np.int64(2)), validate=False)
        assert wait_for(lambda: sub.queued == 3)
        got = [r.message for r in sub.drain()]
        assert [m.seq for m in got] == [1, 2, 3]
        assert got[0].engaged and got[0].position == POSE["position"]
        assert got[1].position == (0.1, 0.2, 0.3) and got[1].engaged is False  # default filled
        assert got[2].buttons == 2 and type(got[2].buttons) is int


def test_a_blank_map_holds_every_field_in_wire_order_with_fresh_factory_values() -> None:
    blank, factories = blank_map(s.VFStatus)
    message = s.VFStatus(epoch=1, seq=2, send_time_ns=3)
    assert list(blank) == list(to_dict(message))  # the same keys, in the same order
    assert [name for name, value in blank.items() if value is REQUIRED] == [
        "epoch", "seq", "send_time_ns", "active_ribs", "active_cones"
    ]  # fmt: skip
    assert {name for name, _ in factories} == {"active_ribs", "active_cones"}


def test_send_fields_validates_on_the_sending_side_when_asked(hub_and_peer) -> None:
    hub, _ = hub_and_peer
    with Site("leader", "t", hub, stats_period_s=0) as ld:
        pub = ld.publisher(ld.keys.leader_cmd, s.LeaderCommand)
        assert VALIDATE_SEND  # PLEURA_VALIDATE_SEND=1 in the tests
        fields = pub.fields()
        fields["position"] = POSE["position"]
        with pytest.raises(ValidationError, match="orientation"):
            pub.send_fields(fields)
        fields = pub.fields()
        fields.update(POSE)
        fields["buttons"] = -1
        with pytest.raises(ValidationError, match="buttons"):
            pub.send_fields(fields)
        assert pub.seq == 0  # refused maps spend no seq number
        fields = pub.fields()
        fields.update(POSE)
        pub.send_fields(fields)
        # stamped in place, as on the unvalidated path: a sender may read its stamps back
        assert fields["seq"] == pub.seq == 1 and fields["epoch"] == ld.epoch
        assert fields["send_time_ns"] > 0
        with pytest.raises(ValidationError, match="buttons"):
            pub.publish(**POSE, buttons=-1)
        assert pub.seq == 1  # nor do refused keywords: the next message follows on
        assert pub.publish(**POSE).seq == 2


def test_publish_takes_a_model_or_its_fields_and_stamps_it_as_its_own(hub_and_peer) -> None:
    hub, _ = hub_and_peer
    with Site("leader", "t", hub, stats_period_s=0) as ld:
        pub = ld.publisher(ld.keys.leader_cmd, s.LeaderCommand)
        built = s.LeaderCommand(epoch=5, seq=99, send_time_ns=1, **POSE)
        sent = pub.publish(built)
        assert (sent.epoch, sent.seq) == (ld.epoch, 1) and sent.send_time_ns > 1
        assert sent.position == built.position
        assert pub.publish(**POSE).seq == 2
        with pytest.raises(TypeError):
            pub.publish(built, engaged=True)  # a message or its fields, not both
        with pytest.raises(TypeError):
            pub.publish(s.EStop(epoch=1, seq=1, send_time_ns=1, engaged=True))
        assert pub.seq == 2
        assert ld.sim_time_ns() is None  # on the wall clock


def test_handlers_get_one_read_only_message_type_per_schema(hub_and_peer) -> None:
    """A flat schema arrives as its twin (schemas.fast_decoder) on every path: msgspec's
    fast one, pydantic's for what msgspec refuses (a number sent as a string, which
    pydantic's lax mode takes), and the newest-sample view."""
    with _command_link(hub_and_peer) as (ld, sub):
        latest = ld.subscribe_latest(ld.keys.leader_cmd, s.LeaderCommand)
        sent = ld.publisher(ld.keys.leader_cmd, s.LeaderCommand).publish(**POSE)
        lax = to_dict(s.LeaderCommand(epoch=sent.epoch, seq=2, send_time_ns=2, **POSE))
        lax["buttons"] = "3"
        ld.session.put(ld.keys.leader_cmd, ormsgpack.packb(lax))
        assert wait_for(lambda: sub.queued == 2)
        assert wait_for(lambda: latest.latest() is not None)
        got = [r.message for r in sub.drain()] + [latest.latest().message]
        twin = fast_decoder(s.LeaderCommand).twin
        assert [type(m) for m in got] == [twin] * 3
        assert got[0].to_model() == sent and (got[1].seq, got[1].buttons) == (2, 3)
        with pytest.raises(AttributeError):
            got[0].engaged = True


def test_round_trips_a_site_measures_go_out_with_its_link_statistics(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    with Site("leader", "t", hub, stats_period_s=0.2) as ld:
        ld.subscribe(ld.keys.follower_state, s.FollowerState)
        measured: list[tuple[float, float] | None] = [None]
        ld.report_round_trips(ld.keys.follower_state, lambda: measured[0])
        with Site("gui", "t", peer, stats_period_s=0) as gui:
            assert _connected(ld, gui)
            stats = gui.subscribe(gui.keys.net_stats("leader"), s.LinkStatistics)
            reported: list = []  # the leader's follower/state stream, report by report

            def reports() -> list:
                for r in stats.drain():
                    reported.extend(x for x in r.message.streams if x.key == ld.keys.follower_state)
                return reported

            assert wait_for(lambda: len(reports()) > 0, 3.0)
            assert reported[-1].rtt_us_p50 is None  # nothing measured yet
            measured[0] = (850.0, 2100.0)
            assert wait_for(lambda: reports()[-1].rtt_us_p50 is not None, 3.0)
            assert (reported[-1].rtt_us_p50, reported[-1].rtt_us_p99) == (850.0, 2100.0)
