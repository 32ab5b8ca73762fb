"""The patient-specific anatomy model the fixtures and the GUI use (fitted, never the truth)."""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from schemas.base import FiniteFloat, StreamMessage, Vec3
from schemas.bulk_array import BulkSpec

Points = Annotated[np.ndarray, BulkSpec("f4", (None, 3))]
Triangles = Annotated[np.ndarray, BulkSpec("i4", (None, 3))]
Side = Literal["right", "left"]


class RibTube(BaseModel):
    """Watertight elliptical tube swept along one rib's centre line on the skin."""

    model_config = ConfigDict(extra="ignore", arbitrary_types_allowed=True)

    rib: int = Field(ge=1, le=12)
    side: Side
    vertices: Points
    faces: Triangles
    centre_line: Points
    mean_border_distance_m: FiniteFloat
    major_axis_m: FiniteFloat
    minor_axis_m: FiniteFloat

    @property
    def rib_id(self) -> int:
        """side * 100 + rib (right = 1, left = 2), as VFStatus reports it."""
        return (1 if self.side == "right" else 2) * 100 + self.rib


class ExamPoint(BaseModel):
    """A LUS exam point on the skin, named after its intercostal space."""

    model_config = ConfigDict(extra="ignore")

    name: str
    side: Side
    intercostal_space: int = Field(ge=1, le=11)
    position: Vec3
    normal: Vec3
    """Unit skin normal pointing into the body (the probe's z at the ideal pose)."""
    rib_direction: Vec3


class AnatomyModel(StreamMessage):
    """Skin, rib tubes, exam points and fit report, all in frame `frame_id`."""

    SCHEMA: ClassVar[str] = "pleura.AnatomyModel"
    VERSION: ClassVar[str] = "1.0"
    HAS_BULK: ClassVar[bool] = True

    model_id: str
    subject_id: str
    frame_id: str = "robot_base"
    body_model: str = "anny"
    skin_vertices: Points
    skin_faces: Triangles
    skin_face_normals: Points
    """Unit face normals pointing out of the body."""
    rib_direction: Points
    """Per skin face, unit rib direction tangent to the skin, one consistent sign."""
    tubes: list[RibTube] = Field(default_factory=list)
    exam_points: list[ExamPoint] = Field(default_factory=list)
    parameters: dict[str, Any] = Field(default_factory=dict)
    fit_metrics: dict[str, FiniteFloat] = Field(default_factory=dict)
    timings_s: dict[str, FiniteFloat] = Field(default_factory=dict)
