"""The ultrasound site over real Zenoh: FollowerState in, UltrasoundFrame and exam events out."""

from __future__ import annotations

import threading
import time

import numpy as np
from pleura_testing import observe_for, wait_for

from schemas import ExamEvent, FollowerState, UltrasoundFrame
from services.site.site import Site
from services.ultrasound.site import UltrasoundSite


def _state_fields(position, orientation, wrench) -> dict:
    zeros = [0.0] * 7
    return dict(
        q=zeros,
        dq=zeros,
        tau=zeros,
        tcp_position=tuple(position),
        tcp_orientation=tuple(orientation),
        wrench=tuple(float(w) for w in wrench),
        reference_position=tuple(position),
        reference_orientation=tuple(orientation),
        constrained_position=tuple(position),
        constrained_orientation=tuple(orientation),
        mode="engaged",
    )


def test_frames_at_25_hz_and_the_acquisition_events(hub_and_peer, simulator, poses) -> None:
    hub, peer = hub_and_peer
    q = poses.quat(poses.normal)
    intercostal = _state_fields(
        (poses.skin_x + 0.002, 0.0, poses.intercostal_z), q, poses.pressing(3.0)
    )
    on_rib = _state_fields((poses.skin_x + 0.002, 0.0, poses.rib_z), q, poses.pressing(3.0))
    pose = {"fields": intercostal}
    publishing = threading.Event()
    publishing.set()
    stop = threading.Event()
    with Site("follower", "ust", hub, stats_period_s=0) as follower:
        frames = follower.subscribe(follower.keys.follower_us, UltrasoundFrame)
        events = follower.subscribe(follower.keys.exam_events, ExamEvent)
        state = follower.publisher(follower.keys.follower_state, FollowerState)

        def follower_loop() -> None:  # a stand-in follower: its state at 500 Hz
            while not stop.wait(0.002):
                if publishing.is_set():
                    state.publish(**pose["fields"])

        feeder = threading.Thread(target=follower_loop, daemon=True)
        feeder.start()
        with Site("ultrasound", "ust", peer, stats_period_s=0) as site:
            us = UltrasoundSite(site, simulator, rate_hz=25.0)
            runner = threading.Thread(target=us.run, daemon=True)
            runner.start()
            try:
                got: list = []
                kinds: list[ExamEvent] = []

                def seen(kind: str) -> bool:
                    kinds.extend(r.message for r in events.drain())
                    return any(e.kind == kind for e in kinds)

                assert wait_for(lambda: seen("us.valid_acquisition"), 8.0)
                got += frames.drain()
                # ~25 Hz: count what arrived over the last second.
                last = got[-1].recv_ns
                recent = [r for r in got if last - r.recv_ns <= 1_000_000_000]
                assert 20 <= len(recent) <= 30
                frame = got[-1].message
                assert isinstance(frame, UltrasoundFrame)
                assert frame.image.shape == (256, 128) and frame.image.dtype == np.uint8
                assert frame.valid and frame.in_contact and frame.pleura_visible_fraction >= 0.8
                assert frame.width_m == 0.04 and frame.depth_m == 0.07
                assert np.allclose(frame.probe_position, intercostal["tcp_position"])
                first_valid = next(e for e in kinds if e.kind == "us.frame_valid")
                acquired = next(e for e in kinds if e.kind == "us.valid_acquisition")
                assert first_valid.site == acquired.site == "ultrasound"
                assert acquired.values["held_s"] >= 2.0
                assert acquired.values["visible_fraction"] >= 0.8
                assert abs(acquired.values["tilt_deg"]) < 1.0
                assert acquired.send_time_ns - first_valid.send_time_ns >= 1.95e9
                # On a rib: shadowed, invalid, said once.
                pose["fields"] = on_rib
                assert wait_for(lambda: seen("us.frame_invalid"), 2.0)
                invalid = next(e for e in kinds if e.kind == "us.frame_invalid")
                assert "visible 0%" in invalid.detail and invalid.values["visible_fraction"] == 0.0
                assert wait_for(lambda: any(not r.message.valid for r in frames.drain()), 1.0)
                # The follower falls silent: frames stop once its last state is 0.5 s old.
                publishing.clear()
                silent_ns = time.monotonic_ns()
                last = [silent_ns]

                def stopped() -> bool:  # the state is stale, and no frame for 5 periods
                    arrived = frames.drain()
                    last[0] = arrived[-1].recv_ns if arrived else last[0]
                    now = time.monotonic_ns()
                    return now - silent_ns > 500_000_000 and now - last[0] > 200_000_000

                assert wait_for(stopped, 3.0)
                observe_for(0.5)  # and a window in which none comes
                assert frames.drain() == []
            finally:
                us.stop()
                runner.join(5)
                stop.set()
                feeder.join(5)
    assert us.failures == 0
    _, p99 = us.synthesis_ms()
    assert p99 < 50.0
