"""Run-time rule changes through the control queryable between real Zenoh sessions.

A leader Site publishes LeaderCommand at 1 kHz over loopback; the follower Site's inbound
rule is changed with `pleura net set` (the real CLI code, in its own Zenoh session) and the
measured one-way delay (same machine, CLOCK_MONOTONIC on both ends) follows.
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from typing import NamedTuple

import numpy as np
import pytest
from pleura_testing import wait_for, wait_subscribed

from schemas import LatencyRule, LeaderCommand, NetworkSettings
from services.cli import net as net_cli
from services.site.network_control import (
    NetworkControlError,
    get_network_settings,
    set_network_rules,
)
from services.site.rate_loop import FixedRateLoop
from services.site.site import Received, Site

SESSION = "nettest"


def pleura_net(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="pleura")
    net_cli.register(parser.add_subparsers(dest="verb"))
    args = parser.parse_args(["net", *argv])
    return args.run(args)


@pytest.fixture
def link(hub_and_peer):
    hub, peer = hub_and_peer
    follower = Site("follower", SESSION, hub, stats_period_s=0).open()
    leader = Site("leader", SESSION, peer, stats_period_s=0).open()
    samples: list[tuple[int, int, int]] = []

    def on_cmd(received: Received[LeaderCommand]) -> None:
        message = received.message
        samples.append((message.send_time_ns, received.recv_ns, message.seq))

    follower.subscribe(follower.keys.leader_cmd, LeaderCommand, on_cmd)
    publisher = leader.publisher(leader.keys.leader_cmd, LeaderCommand)
    loop = FixedRateLoop(1_000_000)

    def body(cycle: int, deadline_ns: int) -> None:
        publisher.publish(position=(0.1, 0.0, 0.3), orientation=(1.0, 0.0, 0.0, 0.0))

    sender = threading.Thread(target=loop.run, args=(body,), daemon=True)
    sender.start()
    try:
        assert wait_for(lambda: len(samples) > 50, 10.0), "no samples over loopback"
        yield follower, leader, samples, hub.listen[0]
    finally:
        loop.stop()
        sender.join(2.0)
        leader.close()
        follower.close()


class Window(NamedTuple):
    delays_ms: np.ndarray
    received: float
    """The fraction of what was sent over the window that arrived (its seq span)."""


def one_way_ms(samples: list[tuple[int, int, int]], since_ns: int, count: int) -> Window:
    """One-way delays (ms) of the first `count` samples sent from `since` on: `count` ms of
    the 1 kHz stream on an idle machine; a loaded one's sender, skipping cycles, takes
    longer, and is waited for."""

    def sent_since() -> list[tuple[int, int, int]]:
        return [x for x in list(samples) if x[0] >= since_ns]

    wait_for(lambda: len(sent_since()) >= count, count / 1000 + 10.0, 0.05)
    window = sent_since()[:count]
    span = window[-1][2] - window[0][2] + 1 if window else 1
    return Window(np.array([(r - s) / 1e6 for s, r, _ in window]), len(window) / span)


def test_delay_changes_at_run_time_through_the_queryable(link, capsys):
    follower, leader, samples, endpoint = link
    base = one_way_ms(samples, time.monotonic_ns(), 500)
    assert len(base.delays_ms) == 500 and base.received > 0.8
    assert np.median(base.delays_ms) < 2.0

    # `pleura net set` from a third session: follower's inbound delay 20 ms.
    rc = pleura_net(
        "set",
        "--session",
        SESSION,
        "--site",
        "follower",
        "--connect",
        endpoint,
        "--delay",
        "20ms",
        "--net-keys",
        "pleura/*/leader/cmd",
        "--json",
    )
    assert rc == 0
    t_set = time.monotonic_ns()
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert printed["site"] == "follower" and printed["rules"][0]["delay_ms"] == 20.0
    assert follower.injector.rule_for(follower.keys.leader_cmd, "in").delay_ms == 20.0
    window = one_way_ms(samples, t_set + 5_000_000, 1000)
    assert len(window.delays_ms) == 1000 and window.received > 0.9  # no loss
    d20 = window.delays_ms
    assert np.median(d20) == pytest.approx(20.0, abs=0.5)
    assert np.percentile(np.abs(d20 - 20.0), 90) < 1.5  # p99: the benchmark's job

    # Sweep on without restart, from the leader's own session: 50 ms.
    settings = set_network_rules(
        leader.session, SESSION, "follower", [LatencyRule(key_expr="pleura/**", delay_ms=50.0)]
    )
    t_set = time.monotonic_ns()
    assert settings.rules[0].delay_ms == 50.0
    d50 = one_way_ms(samples, t_set + 5_000_000, 1000).delays_ms
    assert np.median(d50) == pytest.approx(50.0, abs=0.5)
    assert np.percentile(np.abs(d50 - 50.0), 90) < 1.5
    seqs_in_order = follower.received_streams.counters(follower.keys.leader_cmd)[0].sequence
    assert seqs_in_order.reordered == 0  # FIFO kept across the rule changes
    # No loss rule: what is lost here is Zenoh's DROP congestion control when the CPU is
    # starved (REAL_TIME queue of 2 batches); an injector losing samples would show here.
    assert seqs_in_order.lost < 0.1 * seqs_in_order.received

    # `pleura net get` reads it back; --clear removes it and the delay is gone again.
    assert pleura_net("get", "--session", SESSION, "--site", "follower", "--connect", endpoint) == 0
    out = capsys.readouterr().out
    assert "delay 50 ms" in out
    assert (
        pleura_net(
            "set", "--session", SESSION, "--site", "follower", "--connect", endpoint, "--clear"
        )
        == 0
    )
    t_set = time.monotonic_ns()
    after = one_way_ms(samples, t_set + 100_000_000, 500).delays_ms  # past the 50 ms backlog
    assert np.median(after) < 2.0
    assert get_network_settings(leader.session, SESSION, "follower").rules == []


def test_settings_are_published_when_changed(link):
    follower, leader, _samples, _ = link
    seen: list[NetworkSettings] = []
    leader.subscribe(
        leader.keys.net_settings("follower"), NetworkSettings, lambda r: seen.append(r.message)
    )
    assert wait_subscribed(follower.session, leader.keys.net_settings("follower"))
    set_network_rules(leader.session, SESSION, "follower", [LatencyRule(delay_ms=3.0)])
    assert wait_for(lambda: any(s.rules and s.rules[0].delay_ms == 3.0 for s in seen), 3.0)


def test_bad_rules_are_refused_and_unknown_sites_time_out(link):
    follower, leader, _samples, endpoint = link
    with pytest.raises(NetworkControlError, match="refused"):
        set_network_rules(
            leader.session, SESSION, "follower", [LatencyRule(key_expr="pleura//bad")]
        )
    assert follower.injector.rules == []
    with pytest.raises(NetworkControlError, match="no site 'nobody'"):
        get_network_settings(leader.session, SESSION, "nobody", timeout_s=0.5)
    with pytest.raises(ValueError, match="--delay"):
        pleura_net(
            "set",
            "--session",
            SESSION,
            "--site",
            "follower",
            "--connect",
            endpoint,
            "--delay",
            "later",
        )


def test_outbound_rule_of_the_sender_set_through_the_hub(link, capsys):
    """The CLI reaches a site that is not the one it connects to (gossip), and an outbound
    rule delays what that site sends."""
    follower, leader, samples, endpoint = link
    rc = pleura_net(
        "set",
        "--session",
        SESSION,
        "--site",
        "leader",
        "--connect",
        endpoint,
        "--delay",
        "15ms",
        "--net-direction",
        "out",
    )
    assert rc == 0
    t_set = time.monotonic_ns()
    assert "out pleura/**: delay 15 ms" in capsys.readouterr().out
    assert follower.injector.rules == []
    window = one_way_ms(samples, t_set + 5_000_000, 500)
    assert len(window.delays_ms) == 500 and window.received > 0.8
    d15 = window.delays_ms
    assert np.median(d15) == pytest.approx(15.0, abs=0.5)
    assert leader.injector.delayed > 400
