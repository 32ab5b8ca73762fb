"""Ideal probe frame R^c from the skin under the TCP, Slerp-filtered (paper, §Conic VF).

z = mean skin normal of ~30 faces around the TCP, pointing INTO the body (the probe's z
leaves the transducer face toward the patient; the model's normals point out); x = rib
direction projected normal to z, its sign chosen against the probe's current x so the cones
never demand a 180° turn; y = z × x. Filtered by Slerp with step 0.1 per nominal cycle,
as a rate (1 − 0.9^(dt/1 ms)), the quaternion hemisphere checked first.
"""

from __future__ import annotations

import math

from services.geometry.so3 import (
    Matrix,
    Quat,
    frame_matrix,
    from_matrix,
    slerp,
    to_matrix_normalising,
)
from services.vf.skin_neighbourhood import SkinNeighbourhood


class IdealFrame:
    def __init__(
        self,
        skin: SkinNeighbourhood,
        slerp_step: float = 0.1,
        nominal_dt: float = 0.001,
        refresh_m: float = 0.0002,
    ) -> None:
        self.skin = skin
        self._log_keep = math.log(1.0 - slerp_step) / nominal_dt
        self._refresh2 = refresh_m * refresh_m
        self.q: Quat | None = None  # filtered
        self.target: Quat | None = None
        self.skin_distance = math.inf
        self._at: tuple[float, float, float] | None = None
        self._raw: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None

    def reset(self, q: Quat | None = None) -> None:
        self.q = q
        self.target = None
        self._at = None
        self._raw = None

    def update(self, x: tuple[float, float, float], probe_x: tuple[float, float, float],
               dt: float) -> Matrix | None:  # fmt: skip
        """Filtered ideal frame at TCP position x; None until the skin was ever in reach."""
        at = self._at
        if at is None or (
            (x[0] - at[0]) ** 2 + (x[1] - at[1]) ** 2 + (x[2] - at[2]) ** 2 > self._refresh2
        ):
            res = self.skin.query(x)
            self._at = x
            if res is None:
                self._raw = None
                self.skin_distance = math.inf
            else:
                n, rib, dist = res
                self._raw = ((-n[0], -n[1], -n[2]), rib)
                self.skin_distance = dist
        if self._raw is not None:
            z, rib = self._raw
            if rib[0] * probe_x[0] + rib[1] * probe_x[1] + rib[2] * probe_x[2] < 0.0:
                rib = (-rib[0], -rib[1], -rib[2])
            m = frame_matrix(z, rib)
            if m is not None:
                self.target = from_matrix(m)
        if self.target is None:
            return None
        if self.q is None:
            self.q = self.target
        else:
            alpha = 1.0 - math.exp(self._log_keep * dt)
            self.q = slerp(self.q, self.target, alpha)
        return to_matrix_normalising(self.q)
