"""Zenoh session configuration: a JSON5 file under deploy/ plus command-line overrides.

Multicast scouting is off by default (labs and hospitals rarely want it, and CI machines
share networks): sites find each other through explicit endpoints, and gossip scouting over
those links completes the mesh of peers.
"""

from __future__ import annotations

import json
import socket
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

DEPLOY_DIR = Path(__file__).resolve().parents[2] / "deploy"
DEFAULT_HUB = "tcp/127.0.0.1:7447"
"""Where the follower listens by default; other sites on the same machine connect to it."""


@dataclass
class TransportOptions:
    """How a site joins the Zenoh network. Empty lists keep what the config file says."""

    config_file: Path | None = None
    mode: str | None = None
    listen: list[str] = field(default_factory=list)
    connect: list[str] = field(default_factory=list)
    multicast_scouting: bool = False

    @classmethod
    def for_site(cls, site: str, **overrides: object) -> TransportOptions:
        path = DEPLOY_DIR / f"{site}.json5"
        options = cls(config_file=path if path.exists() else None)
        for key, value in overrides.items():
            if value not in (None, [], ()):
                setattr(options, key, value)
        return options


PLEURA_DEFAULTS = {
    # Zenoh queues 2 batches per priority by default; a briefly starved sender then drops
    # 1 kHz control samples after 1 ms. Eight batches ride out a few ms of starvation.
    "transport/link/tx/queue/size/real_time": 8,
    "transport/link/tx/queue/size/interactive_high": 4,
}
"""What the deploy/ configs set too; applied when a site runs without a config file."""


def build_config(options: TransportOptions) -> zenoh.Config:
    if options.config_file is not None:
        if not Path(options.config_file).exists():
            raise FileNotFoundError(f"zenoh config {options.config_file} does not exist")
        config = zenoh.Config.from_file(str(options.config_file))
    else:
        config = zenoh.Config()
        for key, value in PLEURA_DEFAULTS.items():
            config.insert_json5(key, json.dumps(value))
    if options.mode is not None:
        if options.mode not in ("peer", "client", "router"):
            raise ValueError(f"mode must be peer, client or router, not {options.mode!r}")
        config.insert_json5("mode", json.dumps(options.mode))
    if options.listen:
        config.insert_json5("listen/endpoints", json.dumps(list(options.listen)))
    if options.connect:
        config.insert_json5("connect/endpoints", json.dumps(list(options.connect)))
    config.insert_json5("scouting/multicast/enabled", json.dumps(options.multicast_scouting))
    config.insert_json5("timestamping/enabled", "true")
    return config


def open_session(options: TransportOptions) -> zenoh.Session:
    """Open a session; use it as a context manager so it is always closed."""
    return zenoh.open(build_config(options))


def free_loopback_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now (demos, benchmarks)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
