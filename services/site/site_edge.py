"""What a site's publishers and subscriptions use of it (so they need not import Site).

`Site` (site.py) is the one implementation; it creates its publishers and subscriptions and
passes itself, and this Protocol keeps the dependency one way: site.py imports them, they
import only this.
"""

from __future__ import annotations

from typing import Protocol

import zenoh

from services.site.clock import Clock
from services.site.network_injector import NetworkInjector
from services.site.sim_time_hold import SimTimeHold
from services.site.stream_counters import ReceivedStreams


class SiteEdge(Protocol):
    name: str
    epoch: int
    """The sender epoch this site stamps on every stream message."""
    clock: Clock
    injector: NetworkInjector
    """The injected network model both directions pass through."""
    session: zenoh.Session
    received_streams: ReceivedStreams
    """The counters of every key the site receives."""

    @property
    def sim_hold(self) -> SimTimeHold | None:
        """The lockstep hold of simulated-time messages; None on a wall clock."""
        ...
