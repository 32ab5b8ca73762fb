"""Lockstep over Zenoh: the follower's simulated time drives the leader, reproducibly."""

from __future__ import annotations

import threading
import time

from pleura_testing import wait_for

from services.follower.site import FollowerSite, build_simulated_arm
from services.leader.scripted_device import FigureEightDevice
from services.leader.site import LeaderSite
from services.site.lockstep import LockstepDriver, LockstepParticipant
from services.site.site import Site


def _run_once(hub, peer, cycles: int):
    driver = LockstepDriver(["leader"], period_ns=1_000_000)
    participant = LockstepParticipant()
    arm = build_simulated_arm()
    with Site("follower", "ls", hub, clock=driver, stats_period_s=0) as fs, Site(
        "leader", "ls", peer, clock=participant, stats_period_s=0
    ) as ls:
        driver.attach(fs)
        participant.attach(ls)
        assert wait_for(lambda: len(fs.session.info.peers_zid()) > 0)
        follower = FollowerSite(fs, arm)
        leader = LeaderSite(ls, FigureEightDevice(period_s=0.5, amplitude_m=(0.02, 0.01)))
        seen: list[tuple[int, int | None, tuple]] = []

        def record(k: int, deadline: int) -> None:
            latest = follower._commands.latest()  # what this cycle is about to drain
            follower.cycle(k, deadline)
            if latest is not None:
                cmd = latest.message
                seen.append((deadline, cmd.sim_time_ns, cmd.position))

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
    return seen, final_q, mode, wall


def test_lockstep_is_reproducible_and_each_cycle_sees_the_previous_tick(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    first, q1, mode, _ = _run_once(hub, peer, 400)
    second, q2, _, _ = _run_once(hub, peer, 400)
    assert len(first) >= 390
    assert mode == "engaged"  # the simulated arm followed the leader
    # The follower at tick k holds the leader's command of tick k-1: no race.
    assert all(sent_at == tick - 1_000_000 for tick, sent_at, _ in first)
    assert first == second
    assert (q1 == q2).all()  # same seed, same physics, to the last bit
