"""The follower site over real Zenoh: it follows a leader, and its safety rules fire on the
wire's inputs (a killed leader, the e-stop key), each transition published as an event."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from pleura_testing import wait_for

from schemas import EStop, ExamEvent, FollowerState
from services.follower.simulation.simulated_arm import build_simulated_arm
from services.follower.site.follower_site import FollowerSite
from services.leader.scripted_device import FigureEightDevice
from services.leader.site import LeaderSite
from services.site.site import Site
from services.site.zenoh_config import TransportOptions


@contextmanager
def running_follower(session: str, hub: TransportOptions) -> Iterator[FollowerSite]:
    """A simulated follower site running its 1 kHz loop on a thread of this process."""
    with Site("follower", session, hub, stats_period_s=0) as fs:
        follower = FollowerSite(fs, build_simulated_arm())
        runner = threading.Thread(target=follower.run, daemon=True)
        runner.start()
        try:
            yield follower
        finally:
            follower.stop()
            runner.join(5)
            follower.close()


def _engaged(states, echo_epoch: int | None = None) -> int:
    """Engaged follower states queued so far (echoing `echo_epoch`'s commands, if given)."""
    return sum(
        1
        for r in states.peek()
        if r.message.mode == "engaged" and echo_epoch in (None, r.message.echo_epoch)
    )


def test_follower_follows_then_holds_retracts_and_estops(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    with running_follower("fz", hub) as follower:
        with Site("observer", "fz", peer, stats_period_s=0) as obs:
            events = obs.subscribe(obs.keys.exam_events, ExamEvent)
            states = obs.subscribe(obs.keys.follower_state, FollowerState, maxlen=100_000)
            with Site("leader", "fz", peer, stats_period_s=0) as ls:
                device = FigureEightDevice(period_s=2.0, amplitude_m=(0.03, 0.02))
                leader = LeaderSite(ls, device)
                lt = threading.Thread(target=leader.run, daemon=True)
                lt.start()
                assert wait_for(lambda: follower.core.gate.mode == "engaged", 10.0)
                # The leader runs until the arm has followed it for 500 cycles (about 2 s
                # on an idle machine; a loaded one takes longer to get there).
                assert wait_for(lambda: _engaged(states) > 500, 30.0, 0.1)
                leader.stop()
                lt.join(10)
            # The leader is gone: hold within the 20 ms timeout, then retract.
            assert wait_for(lambda: follower.core.gate.mode == "retract", 3.0)
            kinds: list[str] = []

            def seen(kind: str) -> bool:
                kinds.extend(r.message.kind for r in events.drain())
                return kind in kinds

            assert wait_for(lambda: seen("safety.retract"), 2.0)
            assert kinds.index("safety.engaged") < kinds.index("safety.hold")
            assert kinds.index("safety.hold") < kinds.index("safety.retract")
            # The arm tracked the figure-eight while engaged.
            engaged = [r.message for r in states.drain() if r.message.mode == "engaged"]
            assert len(engaged) > 500
            err = [
                np.linalg.norm(np.subtract(s.tcp_position, s.constrained_position))
                for s in engaged[-200:]
            ]
            # Impedance without feed-forward lags by about D·v/K = 2ξ√(Λ/K)·v: about
            # 10 mm at this figure-eight's 0.1 m/s peak speed, with Λ ≈ 3 kg.
            assert max(err) < 0.02
            assert max(abs(f) for s in engaged for f in s.wrench[:3]) < 10.0
            # The e-stop key stops it at once.
            estop = obs.publisher(obs.keys.estop, EStop)
            assert wait_for(lambda: estop.matched)
            estop.publish(engaged=True, source="test", reason="unit test")
            assert wait_for(lambda: follower.core.gate.mode == "estop", 2.0)
            assert wait_for(
                lambda: any(r.message.kind == "safety.estop" for r in events.drain()), 2.0
            )


def test_leader_phase_locks_its_commands_to_the_follower_cycle(hub_and_peer) -> None:
    """Whatever phase the two loops start at, the commands end up waiting about the lock's
    target at the follower (measured there, on its own clock)."""
    hub, peer = hub_and_peer
    with running_follower("fp", hub):
        with Site("observer", "fp", peer, stats_period_s=0) as obs:
            states = obs.subscribe(obs.keys.follower_state, FollowerState, maxlen=100_000)
            with Site("leader", "fp", peer, stats_period_s=0) as ls:
                leader = LeaderSite(ls, FigureEightDevice(period_s=4.0))
                assert leader.phase_lock is not None
                lt = threading.Thread(target=leader.run, daemon=True)
                lt.start()
                # Until 3000 engaged cycles of this leader's commands (about what a 4 s run
                # gives an idle machine): the lock has had its time, however loaded.
                assert wait_for(lambda: _engaged(states, ls.epoch) > 3000, 40.0, 0.1)
                leader.stop()
                lt.join(15)
            lock = leader.phase_lock
            echoed = [
                r.message.echo_age_ns
                for r in states.drain()
                if r.message.echo_epoch == ls.epoch and r.message.mode == "engaged"
            ]
            assert len(echoed) > 1500
            waits = np.array(echoed[-1000:])
            # Unlocked, the median is anywhere in 0–1 ms. The tolerance leaves room for a
            # loaded machine, where the follower's late cycle starts lengthen every wait.
            assert abs(np.median(waits) - lock.target_wait_ns) < 250_000
