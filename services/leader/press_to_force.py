"""Pressing the probe onto the skin to a contact force, as the operator does it by feel.

The operator's intent moves along the believed inward normal: at the descent speed while
nothing is felt, then at a speed proportional to the force error (clipped), so the force
settles on the target and is held there against drift, breathing and sweeps. The press counts
as held once the force stayed within the tolerance for `settle_s` (or after `SETTLE_TIMEOUT_S`
in contact: a person who cannot hold the force exactly looks at the image anyway). The depth is
bounded `max_press_depth_m` past the believed skin while nothing is felt, and as far past the
depth of first contact once something was (the belief's depth may be off by centimetres).
"""

from __future__ import annotations

from services.leader.operator_profile import OperatorProfile

SETTLE_TIMEOUT_S = 3.0


class PressToForce:
    """`depth_m`: the intent's depth along the inward normal, 0 at the believed skin point."""

    def __init__(self, profile: OperatorProfile, start_depth_m: float) -> None:
        self.profile = profile
        self.depth_m = float(start_depth_m)
        self._within_since: float | None = None
        self._contact_since: float | None = None
        self.contact_depth_m: float | None = None
        self.settled = False

    def step(self, force_n: float, t_s: float, dt: float) -> float:
        p = self.profile
        touching = force_n >= p.contact_threshold_n
        if not touching:
            rate = p.descend_speed_m_s
            self._contact_since = None
        else:
            rate = p.force_gain_m_s_per_n * (p.target_force_n - force_n)
            rate = max(-p.max_press_speed_m_s, min(p.max_press_speed_m_s, rate))
            if self.contact_depth_m is None:
                self.contact_depth_m = self.depth_m
            if self._contact_since is None:
                self._contact_since = t_s
        deepest = (self.contact_depth_m or 0.0) + p.max_press_depth_m
        self.depth_m = min(self.depth_m + rate * dt, deepest)
        if abs(force_n - p.target_force_n) <= p.force_tolerance_n:
            if self._within_since is None:
                self._within_since = t_s
        else:
            self._within_since = None
        held = self._within_since is not None and t_s - self._within_since >= p.settle_s
        in_contact_long = (
            self._contact_since is not None and t_s - self._contact_since >= SETTLE_TIMEOUT_S
        )
        self.settled = held or in_contact_long
        return self.depth_m
