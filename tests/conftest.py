"""Shared test helpers: free loopback ports and pairs of sites on one Zenoh network."""

from __future__ import annotations

import os

import pytest
from pleura_testing import free_port

os.environ.setdefault("PLEURA_VALIDATE_SEND", "1")
# Offscreen rendering on a machine without a display: chosen before anything imports MuJoCo's
# GL backend (an earlier test importing it with another choice makes rendering fail).
os.environ.setdefault("MUJOCO_GL", "osmesa")


@pytest.fixture
def port() -> int:
    return free_port()


@pytest.fixture
def hub_and_peer(port: int):
    """TransportOptions for a listening hub and a peer that connects to it."""
    from services.site.zenoh_config import TransportOptions

    hub = TransportOptions(listen=[f"tcp/127.0.0.1:{port}"])
    peer = TransportOptions(connect=[f"tcp/127.0.0.1:{port}"], listen=["tcp/127.0.0.1:0"])
    return hub, peer
