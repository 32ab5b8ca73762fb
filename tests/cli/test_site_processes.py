"""The CLI verbs are long-running processes that talk over Zenoh and stop on SIGTERM."""

from __future__ import annotations

import signal
import subprocess
import sys

from pleura_testing import free_port, wait_for

from schemas import FollowerState
from services.site.site import Site
from services.site.zenoh_config import TransportOptions


def pleura(*args: str) -> list[str]:
    return [sys.executable, "-m", "services.cli", *args]


def test_leader_and_follower_processes_exchange_and_stop_cleanly() -> None:
    hub = f"tcp/127.0.0.1:{free_port()}"
    follower = subprocess.Popen(
        pleura("follower", "--session", "clitest", "--listen", hub),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        # The leader's 2 s must overlap the follower's loop: wait for its first state (its
        # start-up, MuJoCo and all, takes seconds on a loaded machine).
        options = TransportOptions(connect=[hub], listen=["tcp/127.0.0.1:0"])
        with Site("observer", "clitest", options, stats_period_s=0) as observer:
            states = observer.subscribe_latest(observer.keys.follower_state, FollowerState)
            assert wait_for(lambda: states.latest() is not None, 90.0, 0.1), "no follower state"
        leader = subprocess.run(
            pleura("leader", "--session", "clitest", "--connect", hub, "--duration", "2"),
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert leader.returncode == 0, leader.stdout + leader.stderr
        assert "2000 cycles" in leader.stdout
        rtt = float(leader.stdout.split("RTT p50 ")[1].split()[0])
        assert 0 < rtt < 5000  # the follower echoed our commands
        follower.send_signal(signal.SIGTERM)
        out, _ = follower.communicate(timeout=15)
        assert follower.returncode == 0, out
        assert "follower:" in out and "cycles" in out
    finally:
        if follower.poll() is None:
            follower.kill()


def test_router_stops_on_sigint() -> None:
    router = subprocess.Popen(
        pleura("router", "--listen", f"tcp/127.0.0.1:{free_port()}"),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    first = router.stdout.readline()  # blocks until the router is up
    assert "running" in first
    router.send_signal(signal.SIGINT)
    out, _ = router.communicate(timeout=15)
    assert router.returncode == 0, first + out


def test_bad_arguments_give_a_clear_error() -> None:
    result = subprocess.run(
        pleura("leader", "--session", "bad/name", "--duration", "0.1"),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert "session name" in result.stderr
