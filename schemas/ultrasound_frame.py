"""An ultrasound B-mode frame (simulated or real) with its objective validity figures."""

from __future__ import annotations

from typing import Annotated, ClassVar

import numpy as np

from schemas.base import FiniteFloat, Quat, StreamMessage, Vec3
from schemas.bulk_array import BulkSpec


class UltrasoundFrame(StreamMessage):
    """Image rows are depth (top = probe face), columns the lateral axis (TCP x).

    `sim_time_ns`: the simulated time the frame shows, on the lockstep clock only (1.1).
    """

    SCHEMA: ClassVar[str] = "pleura.UltrasoundFrame"
    VERSION: ClassVar[str] = "1.1"
    SIM_TIMED: ClassVar[bool] = True
    HAS_BULK: ClassVar[bool] = True

    image: Annotated[np.ndarray, BulkSpec("u1", (None, None))]
    width_m: FiniteFloat
    depth_m: FiniteFloat
    probe_position: Vec3
    probe_orientation: Quat
    in_contact: bool
    pleura_visible_fraction: FiniteFloat = 0.0
    pleura_tilt_rad: FiniteFloat = 0.0
    valid: bool = False
    sim_time_ns: int | None = None
