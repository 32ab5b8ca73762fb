"""A compressed colour frame from one of the follower site's fixed (tripod) cameras.

The paper's baseline operator sees two fixed camera views; these frames carry them at a low
rate. The image stays compressed on the wire (JPEG bytes as a 1-D bulk array): a 320 × 240
view is about 10 kB instead of 230 kB raw, so it never competes with the control streams.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field

from schemas.base import FiniteFloat, Quat, StreamMessage, Vec3
from schemas.bulk_array import BulkSpec


class CameraFrame(StreamMessage):
    """`data` is the encoded image (`format`). Pose: camera to robot base, camera axes as
    OpenCV's (x right, y down, z forward); `intrinsics` the row-major 3 × 3 K matrix.
    `state_seq` is the FollowerState seq whose joints were rendered (simulation)."""

    SCHEMA: ClassVar[str] = "pleura.CameraFrame"
    VERSION: ClassVar[str] = "1.0"
    HAS_BULK: ClassVar[bool] = True

    camera: str
    format: Literal["jpeg", "png"] = "jpeg"
    width: int = Field(gt=0)
    height: int = Field(gt=0)
    data: Annotated[np.ndarray, BulkSpec("u1", (None,))]
    position: Vec3
    orientation: Quat
    intrinsics: list[FiniteFloat] = Field(min_length=9, max_length=9)
    state_seq: int = 0
