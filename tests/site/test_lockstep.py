"""Lockstep over Zenoh: the follower's simulated time drives the leader, reproducibly."""

from __future__ import annotations

import threading
import time

from pleura_testing import wait_for

from schemas.link_statistics import LatencyRule
from services.follower.core.connection_quality import ConnectionQualityConfig
from services.follower.core.follower_core import FollowerCoreConfig
from services.follower.core.safety_gate import SafetyConfig
from services.follower.simulation.simulated_arm import build_simulated_arm
from services.follower.site.follower_site import FollowerSite
from services.leader.scripted_device import FigureEightDevice
from services.leader.site import LeaderSite
from services.site.lockstep import LockstepDriver, LockstepParticipant
from services.site.network_injector import NetworkInjector
from services.site.site import Site


def _run_once(hub, peer, cycles: int, quantum: int = 1, lookahead=None, rules=None, seed=0):
    driver = LockstepDriver(["leader"], period_ns=1_000_000, quantum=quantum, lookahead=lookahead)
    participant = LockstepParticipant()
    arm = build_simulated_arm()
    injector = NetworkInjector(rules or [], seed=seed)
    # The link the safety layer expects: the injected delay, and half the lookahead per way.
    delay_s = (rules[0].delay_ms / 1e3 if rules else 0.0) + (lookahead or quantum) / 2e3
    jitter_s = rules[0].jitter_ms / 1e3 if rules else 0.0
    link = ConnectionQualityConfig(configured_delay_s=delay_s, configured_jitter_s=jitter_s)
    config = FollowerCoreConfig(safety=SafetyConfig(link=link))
    with (
        Site("follower", "ls", hub, clock=driver, stats_period_s=0, injector=injector) as fs,
        Site("leader", "ls", peer, clock=participant, stats_period_s=0) as ls,
    ):
        driver.attach(fs)
        participant.attach(ls)
        assert wait_for(lambda: len(fs.session.info.peers_zid()) > 0)
        follower = FollowerSite(fs, arm, config)
        leader = LeaderSite(ls, FigureEightDevice(period_s=0.5, amplitude_m=(0.02, 0.01)))
        seen: list[tuple[int, int | None, tuple]] = []
        leader_saw: list[tuple[int, int | None]] = []
        leader_cycle = leader.cycle

        def leader_record(k: int, deadline: int) -> None:
            leader_cycle(k, deadline)
            state = leader.latest_state
            leader_saw.append((deadline, state.message.sim_time_ns if state else None))

        leader.cycle = leader_record  # type: ignore[method-assign]

        def record(k: int, deadline: int) -> None:
            due = follower.pending_commands()  # what this cycle is about to drain
            follower.cycle(k, deadline)
            seen.extend((deadline, r.message.sim_time_ns, r.message.position) for r in due)

        leader_thread = threading.Thread(target=leader.run, args=(cycles * 1e-3,))
        leader_thread.start()
        t0 = time.monotonic()
        follower.loop.run(record, max_cycles=cycles)
        wall = time.monotonic() - t0
        leader_thread.join(5)
        leader.stop()
        driver.stop()
        final_q = follower.last_result.q.copy()
        mode = follower.core.gate.mode
    return seen, final_q, mode, wall, leader_saw


def test_lockstep_is_reproducible_and_each_cycle_sees_the_previous_tick(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    first, q1, mode, _, saw = _run_once(hub, peer, 400)
    second, q2, _, _, _ = _run_once(hub, peer, 400)
    assert len(first) >= 390
    assert mode == "engaged"  # the simulated arm followed the leader
    # The follower at tick k holds the leader's command of tick k-1: no race.
    assert all(sent_at == tick - 1_000_000 for tick, sent_at, _ in first)
    assert first == second
    assert (q1 == q2).all()  # same seed, same physics, to the last bit
    # ... and the leader at tick k the follower's state of tick k.
    assert all(state_at in (tick, None) for tick, state_at in saw)


def test_a_quantum_of_cycles_delays_commands_by_it_and_stays_reproducible(hub_and_peer) -> None:
    """Five cycles per hand-off: the follower runs ahead, the leader never sees its future."""
    hub, peer = hub_and_peer
    first, q1, mode, _, saw = _run_once(hub, peer, 400, quantum=5)
    second, q2, _, _, saw2 = _run_once(hub, peer, 400, quantum=5)
    assert len(first) >= 390
    assert mode == "engaged"
    # Every command is applied exactly one quantum after the leader computed it.
    assert all(sent_at == tick - 5_000_000 for tick, sent_at, _ in first)
    # The leader at tick k holds the follower's state of tick k, though the follower had
    # already published up to 4 ticks further when the leader ran it.
    assert sum(state_at == tick for tick, state_at in saw) >= 390
    assert all(state_at in (tick, None) for tick, state_at in saw)
    assert first == second and saw == saw2
    assert (q1 == q2).all()


def test_injected_delay_and_loss_act_in_simulated_time(hub_and_peer) -> None:
    """A 7 ms delay with 2 ms jitter and 1 % loss on the commands, on the lockstep clock:
    each command applies at its simulated send time + lookahead + the model's delay, the
    lost ones never, and a second run with the same seed gives the same to the last bit."""
    hub, peer = hub_and_peer
    rule = LatencyRule(
        key_expr="pleura/ls/leader/cmd", direction="in", delay_ms=7.0, jitter_ms=2.0,
        loss_pct=1.0,
    )  # fmt: skip
    runs = [
        _run_once(hub, peer, 500, quantum=5, lookahead=10, rules=[rule], seed=3) for _ in range(2)
    ]
    (first, q1, mode, _, _), (second, q2, _, _, _) = runs
    assert mode == "engaged"
    lags = [tick - sent_at for tick, sent_at, _ in first if sent_at is not None]
    # lookahead 10 ms + 7 +- 2 ms: never earlier than the lookahead, mostly near 17 ms
    assert min(lags) >= 10_000_000
    assert 14_000_000 <= sorted(lags)[len(lags) // 2] <= 20_000_000
    applied = {sent_at for _, sent_at, _ in first}
    sent = set(range(1_000_000, 480_000_000, 1_000_000))
    assert 1 <= len(sent - applied) <= 15  # about 1 % of the ~480 commands lost
    assert first == second
    assert (q1 == q2).all()


def test_lookahead_shorter_than_the_quantum_is_refused() -> None:
    import pytest

    with pytest.raises(ValueError, match="lookahead"):
        LockstepDriver(["leader"], period_ns=1_000_000, quantum=5, lookahead=2)
