"""The result record of one exam: per point, how long it took and what happened on the way."""

from __future__ import annotations

from typing import ClassVar

from pydantic import BaseModel, ConfigDict, Field

from schemas.base import FiniteFloat, StreamMessage


class PointResult(BaseModel):
    """One exam point. `scored_s` is what a study compares: the time to the first valid
    acquisition, or the budget plus the miss penalty when the point failed."""

    model_config = ConfigDict(extra="ignore")

    name: str
    started_s: FiniteFloat = Field(ge=0)
    """Start of the point's budget, seconds since the exam started."""
    time_to_valid_s: FiniteFloat | None = None
    """From the start of the budget to the first valid acquisition (None: missed)."""
    failed: bool
    scored_s: FiniteFloat = Field(ge=0)
    time_in_contact_s: FiniteFloat = Field(default=0.0, ge=0)
    time_in_shadow_s: FiniteFloat = Field(default=0.0, ge=0)
    """In contact while the pleural line was less than the validity fraction visible."""
    vf_activations: int = Field(default=0, ge=0)
    """Rising edges of the position or orientation fixture being active."""
    max_force_n: FiniteFloat = Field(default=0.0, ge=0)
    """Largest measured per-axis contact force |F_x|, |F_y|, |F_z| (base frame)."""
    rib_contacts: int = Field(default=0, ge=0)
    """Frames entering contact over a rib (the image shadowed across most of its width)."""


class ExamResult(StreamMessage):
    """Published once per exam on `pleura/{session}/exam/result` (and recorded)."""

    SCHEMA: ClassVar[str] = "pleura.ExamResult"
    VERSION: ClassVar[str] = "1.0"
    HAS_BULK: ClassVar[bool] = True

    exam_id: str
    vf_enabled: bool
    operator: str = ""
    seed: int | None = None
    budget_s: FiniteFloat = Field(gt=0)
    miss_penalty_s: FiniteFloat = Field(ge=0)
    points: list[PointResult]
    total_s: FiniteFloat = Field(ge=0)
    failures: int = Field(ge=0)
    aborted: bool = False
    """True when the exam ended before every point was done (stop, timeout, fault)."""
