"""With the lockstep clock, frames and the 2 s rule follow the follower's simulated time."""

from __future__ import annotations

import threading

from pleura_testing import wait_for

from schemas import ExamEvent, FollowerState, UltrasoundFrame
from services.site.lockstep import LockstepDriver, LockstepParticipant
from services.site.rate_loop import FixedRateLoop
from services.site.site import Site
from services.ultrasound.site import UltrasoundSite


def test_frames_every_40_ticks_and_the_acquisition_at_2_s_of_sim_time(
    hub_and_peer, simulator, poses
) -> None:
    hub, peer = hub_and_peer
    q = poses.quat(poses.normal)
    position = (poses.skin_x + 0.002, 0.0, poses.intercostal_z)
    fields = dict(
        q=[0.0] * 7, dq=[0.0] * 7, tau=[0.0] * 7, tcp_position=position, tcp_orientation=q,
        wrench=tuple(float(w) for w in poses.pressing(3.0)), reference_position=position,
        reference_orientation=q, constrained_position=position, constrained_orientation=q,
    )  # fmt: skip
    driver = LockstepDriver(["ultrasound"], period_ns=1_000_000, quantum=5)
    participant = LockstepParticipant()
    ticks = 2100
    with (
        Site("follower", "usls", hub, clock=driver, stats_period_s=0) as fs,
        Site("ultrasound", "usls", peer, clock=participant, stats_period_s=0) as site,
    ):
        driver.attach(fs)
        participant.attach(site)
        assert wait_for(lambda: len(fs.session.info.peers_zid()) > 0)
        frames = fs.subscribe(fs.keys.follower_us, UltrasoundFrame)
        events = fs.subscribe(fs.keys.exam_events, ExamEvent)
        state = fs.publisher(fs.keys.follower_state, FollowerState)
        us = UltrasoundSite(site, simulator)
        runner = threading.Thread(target=us.run, daemon=True)
        runner.start()
        loop = FixedRateLoop(1_000_000, driver, freeze_gc=False, switch_interval_s=None)
        got: list[UltrasoundFrame] = []

        def at(t: int) -> dict:
            """The state of simulated time t: the probe 0.1 um further along y per tick."""
            moved = (position[0], t * 1e-13, position[2])
            return fields | {"tcp_position": moved}

        def arrived() -> bool:
            got.extend(r.message for r in frames.drain())
            return len(got) >= ticks // 40

        try:
            loop.run(lambda k, t: state.publish(**at(t), sim_time_ns=t), max_cycles=ticks)
            assert wait_for(arrived, 5.0)
        finally:
            us.stop()
            driver.stop()
            runner.join(5)
    # One frame per 40 ticks of simulated time (25 Hz), however fast the wall clock went.
    assert us.published == ticks // 40
    # Each frame shows the follower's state of its own instant, though the follower had
    # published later ones by the time the frame was rendered.
    assert [f.sim_time_ns for f in got] == [40_000_000 * (i + 1) for i in range(len(got))]
    assert all(f.probe_position[1] == f.sim_time_ns * 1e-13 for f in got)
    assert all(f.valid for f in got)
    kinds = [r.message for r in events.drain()]
    assert [e.kind for e in kinds] == ["us.frame_valid", "us.valid_acquisition"]
    assert kinds[1].values["held_s"] == 2.0  # exactly: frames at simulated 40 ms steps
