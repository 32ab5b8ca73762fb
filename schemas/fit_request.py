"""Requests to the anatomy service's `pleura/anatomy/fit` queryable and its replies."""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from schemas.base import FiniteFloat, Message, StreamMessage
from schemas.bulk_array import BulkSpec


class Capture(BaseModel):
    """One RGB-D camera: colour + depth (metres) with intrinsics and base-frame extrinsics."""

    model_config = ConfigDict(extra="ignore", arbitrary_types_allowed=True)

    camera_id: str
    colour: Annotated[np.ndarray, BulkSpec("u1", (None, None, 3))] | None = None
    depth_m: Annotated[np.ndarray, BulkSpec("f4", (None, None), finite=False)] | None = None
    points: Annotated[np.ndarray, BulkSpec("f4", (None, 3))] | None = None
    """A point cloud in the camera frame, instead of a depth image."""
    intrinsics: list[FiniteFloat] = Field(min_length=9, max_length=9)
    """Row-major 3×3 K."""
    extrinsics: list[FiniteFloat] = Field(min_length=16, max_length=16)
    """Row-major 4×4 camera-to-base transform."""


class FitRequest(Message):
    SCHEMA: ClassVar[str] = "pleura.FitRequest"
    VERSION: ClassVar[str] = "1.0"
    HAS_BULK: ClassVar[bool] = True

    session: str
    subject_id: str
    units: Literal["m"] = "m"
    captures: list[Capture] = Field(default_factory=list)


class FitReply(Message):
    """Answered at once: a job id (the model comes later on the session's model key)."""

    SCHEMA: ClassVar[str] = "pleura.FitReply"
    VERSION: ClassVar[str] = "1.0"

    accepted: bool
    job_id: str = ""
    cache_hit: bool = False
    error: str = ""


class FitProgress(StreamMessage):
    SCHEMA: ClassVar[str] = "pleura.FitProgress"
    VERSION: ClassVar[str] = "1.0"

    job_id: str
    stage: str
    fraction: FiniteFloat = Field(ge=0.0, le=1.0)
    loss: FiniteFloat | None = None
    message: str = ""
    done: bool = False
    error: str = ""
