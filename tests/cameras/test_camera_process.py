"""`pleura cameras` as a process: JPEG frames of both views over loopback, stops on SIGTERM."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading

import numpy as np
from pleura_testing import wait_for

from schemas import CameraFrame, FollowerState
from schemas.jpeg import decode_image
from services.site.site import Site

POSE = {"position": (0.85, 0.0, 0.4), "orientation": (0.0, 0.7071068, 0.0, 0.7071068)}


def test_the_camera_process_publishes_both_views(hub_and_peer) -> None:
    hub, _ = hub_and_peer
    q = [0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0]
    fields = dict(
        q=q, dq=[0.0] * 7, tau=[0.0] * 7, tcp_position=POSE["position"],
        tcp_orientation=POSE["orientation"], wrench=(0.0,) * 6,
        reference_position=POSE["position"], reference_orientation=POSE["orientation"],
        constrained_position=POSE["position"], constrained_orientation=POSE["orientation"],
    )  # fmt: skip
    stop = threading.Event()
    with Site("follower", "camproc", hub, stats_period_s=0) as follower:
        frames = follower.subscribe("pleura/camproc/follower/camera/*", CameraFrame)
        state = follower.publisher(follower.keys.follower_state, FollowerState)

        def publish() -> None:  # a stand-in follower: its state at about 200 Hz
            while not stop.wait(0.005):
                state.publish(**fields)

        feeder = threading.Thread(target=publish, daemon=True)
        feeder.start()
        cams = subprocess.Popen(
            [sys.executable, "-m", "services.cli", "cameras", "--session", "camproc",
             "--connect", hub.listen[0], "--listen", "tcp/127.0.0.1:0", "--rate", "10"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        try:
            got: dict[str, CameraFrame] = {}

            def both() -> bool:
                for r in frames.drain():
                    got[r.key] = r.message
                return len(got) == 2 and all(f.state_seq > 0 for f in got.values())

            assert wait_for(both, 60.0), got.keys()
            for key, frame in got.items():
                assert key.endswith(("/camera/0", "/camera/1"))
                image = decode_image(frame.data)
                assert image.shape == (frame.height, frame.width, 3) == (240, 320, 3)
                assert image.std() > 10  # a scene, not a blank frame
                assert frame.format == "jpeg" and len(frame.intrinsics) == 9
            cams.send_signal(signal.SIGTERM)
            out, _ = cams.communicate(timeout=20)
            assert cams.returncode == 0, out
            assert "cameras:" in out
        finally:
            stop.set()
            feeder.join(5)
            if cams.poll() is None:
                cams.kill()


def test_frames_of_a_moving_arm_differ() -> None:
    """The renderer follows the joints it is given (the arm moves in the image)."""
    import os

    os.environ.setdefault("MUJOCO_GL", "osmesa")
    from services.cameras.scene_renderer import SceneRenderer
    from services.cameras.viewpoints import tripod_views
    from services.follower.simulation.simulated_arm import build_simulated_arm

    arm = build_simulated_arm()
    views = tripod_views(arm.scene.skin.center, arm.scene.skin.outward_normal)
    renderer = SceneRenderer(arm.scene.model, arm.scene.joint_qpos, 160, 120)
    try:
        renderer.set_joints(arm.q0)
        a = renderer.render(views[0]).astype(int)
        renderer.set_joints(np.asarray(arm.q0) + np.array([0.6, 0.3, 0, 0, 0, 0, 0]))
        b = renderer.render(views[0]).astype(int)
    finally:
        renderer.close()
    assert a.shape == (120, 160, 3)
    assert np.abs(a - b).mean() > 0.5
