"""`pleura estop` and `pleura vf`: they say whether a follower was there to take them."""

from __future__ import annotations

import subprocess

from pleura_testing import cli_env, free_port, pleura_argv, wait_for

from schemas import EStop, VFSwitch
from services.site.site import Site
from services.site.zenoh_config import TransportOptions


def run(tmp_path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        pleura_argv(*args), cwd=tmp_path, env=cli_env(), capture_output=True, text=True,
        timeout=60,
    )  # fmt: skip


def test_with_no_follower_on_the_session_they_fail_and_say_so(tmp_path) -> None:
    port = free_port()
    for verb in (["estop"], ["vf", "off"]):
        done = run(tmp_path, *verb, "--session", "nobody", "--listen", f"tcp/127.0.0.1:{port}")
        assert done.returncode == 1, done.stdout + done.stderr
        assert "no follower subscribes to pleura/nobody/" in done.stdout


def test_a_listening_follower_gets_the_estop_and_the_switch(tmp_path) -> None:
    port = free_port()
    hub = TransportOptions(listen=[f"tcp/127.0.0.1:{port}"])
    with Site("follower", "cli", hub, stats_period_s=0) as follower:
        estops = follower.subscribe(follower.keys.estop, EStop)
        switches = follower.subscribe(follower.keys.vf_switch, VFSwitch)
        connect = ["--session", "cli", "--connect", f"tcp/127.0.0.1:{port}"]
        done = run(tmp_path, "estop", *connect, "--reason", "test")
        assert done.returncode == 0 and "e-stop sent" in done.stdout, done.stdout + done.stderr
        assert wait_for(lambda: estops.queued >= 1, 5.0)
        assert all(r.message.engaged and r.message.reason == "test" for r in estops.drain())
        done = run(tmp_path, "vf", "off", *connect)
        assert done.returncode == 0, done.stdout + done.stderr
        assert wait_for(lambda: switches.queued >= 1, 5.0)
        assert switches.drain()[-1].message.enabled is False
