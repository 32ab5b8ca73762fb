"""`pleura us` as a process of its own: niced, images the follower's pose, stops on SIGTERM."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
from pathlib import Path

from pleura_testing import wait_for

from schemas import FollowerState, UltrasoundFrame
from services.site.site import Site


def _niceness(pid: int) -> int:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[16])  # field 19 of stat: nice


def test_the_us_process_publishes_frames_of_the_follower_pose(hub_and_peer, poses) -> None:
    hub, _ = hub_and_peer
    endpoint = hub.listen[0]
    q = poses.quat(poses.normal)
    position = (poses.skin_x + 0.002, 0.0, poses.intercostal_z)
    fields = dict(
        q=[0.0] * 7, dq=[0.0] * 7, tau=[0.0] * 7, tcp_position=position, tcp_orientation=q,
        wrench=tuple(float(w) for w in poses.pressing(3.0)), reference_position=position,
        reference_orientation=q, constrained_position=position, constrained_orientation=q,
    )  # fmt: skip
    stop = threading.Event()
    with Site("follower", "usproc", hub, stats_period_s=0) as follower:
        frames = follower.subscribe(follower.keys.follower_us, UltrasoundFrame)
        state = follower.publisher(follower.keys.follower_state, FollowerState)

        def publish() -> None:  # a stand-in follower: its state at about 500 Hz
            while not stop.wait(0.002):
                state.publish(**fields)

        feeder = threading.Thread(target=publish, daemon=True)
        feeder.start()
        us = subprocess.Popen(
            [sys.executable, "-m", "services.cli.ultrasound", "us", "--phantom",
             "--session", "usproc", "--connect", endpoint],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        try:
            got: list[UltrasoundFrame] = []

            def enough() -> bool:
                got.extend(r.message for r in frames.drain())
                return len(got) >= 10

            assert wait_for(enough, 30.0)
            assert all(f.valid and f.in_contact for f in got[-5:])
            assert _niceness(us.pid) >= 10
            us.send_signal(signal.SIGTERM)
            out, _ = us.communicate(timeout=15)
            assert us.returncode == 0, out
            assert "ultrasound:" in out and " frames" in out
        finally:
            stop.set()
            feeder.join(5)
            if us.poll() is None:
                us.kill()
