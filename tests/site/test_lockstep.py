"""Lockstep over Zenoh: the follower's time drives the leader, reproducibly."""

from __future__ import annotations

import threading
import time

from pleura_testing import wait_for

from services.follower.site import EchoFollowerSite
from services.leader.scripted_device import FigureEightDevice
from services.leader.site import LeaderSite
from services.site.lockstep import LockstepDriver, LockstepParticipant
from services.site.site import Site


def _run_once(hub, peer, cycles: int) -> tuple[list[tuple[int, int, tuple]], float]:
    driver = LockstepDriver(["leader"], period_ns=1_000_000)
    participant = LockstepParticipant()
    with (
        Site("follower", "ls", hub, clock=driver, stats_period_s=0) as fs,
        Site("leader", "ls", peer, clock=participant, stats_period_s=0) as ls,
    ):
        driver.attach(fs)
        participant.attach(ls)
        assert wait_for(lambda: len(fs.session.info.peers_zid()) > 0)
        follower = EchoFollowerSite(fs)
        leader = LeaderSite(ls, FigureEightDevice())
        seen: list[tuple[int, int, tuple]] = []

        def record(k: int, deadline: int) -> None:
            follower.cycle(k, deadline)
            last = follower._last
            if last is not None:
                cmd = last.message
                seen.append((deadline, cmd.sim_time_ns, cmd.position))

        leader_thread = threading.Thread(target=leader.run, args=(cycles * 1e-3,))
        leader_thread.start()
        t0 = time.monotonic()
        follower.loop.run(record, max_cycles=cycles)
        wall = time.monotonic() - t0
        leader_thread.join(5)
        leader.stop()
        driver.stop()
    return seen, wall


def test_lockstep_is_reproducible_and_each_cycle_sees_the_previous_tick(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    first, _ = _run_once(hub, peer, 300)
    second, _ = _run_once(hub, peer, 300)
    assert len(first) >= 295
    # The follower at tick k always holds the leader's command of tick k-1: no race.
    assert all(sim == tick - 1_000_000 for tick, sim, _ in first)
    assert first == second
