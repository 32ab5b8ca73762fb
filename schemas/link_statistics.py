"""Link statistics and injected-network settings, published per site at 1 Hz."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field

from schemas.base import FiniteFloat, StreamMessage

Direction = Literal["in", "out"]


class StreamStatistics(BaseModel):
    """Receive-side figures of one key over the last reporting window."""

    model_config = ConfigDict(extra="ignore")

    key: str
    received: int = 0
    invalid: int = 0
    lost: int = 0
    reordered: int = 0
    duplicates: int = 0
    new_epochs: int = 0
    rate_hz: FiniteFloat = 0.0
    gap_ms_max: FiniteFloat = 0.0
    rtt_us_p50: FiniteFloat | None = None
    rtt_us_p99: FiniteFloat | None = None


class LinkStatistics(StreamMessage):
    SCHEMA: ClassVar[str] = "pleura.LinkStatistics"
    VERSION: ClassVar[str] = "1.0"
    HAS_BULK: ClassVar[bool] = True

    site: str
    window_s: FiniteFloat = 1.0
    streams: list[StreamStatistics] = Field(default_factory=list)
    injected_dropped: int = 0
    injected_delayed: int = 0
    loop_deadline_misses: int = 0
    loop_cycles: int = 0
    loop_jitter_us_p99: FiniteFloat = 0.0


class GilbertElliott(BaseModel):
    """Two-state burst loss: good→bad with p_good_bad, bad→good with p_bad_good per message."""

    model_config = ConfigDict(extra="forbid")

    p_good_bad: FiniteFloat = Field(ge=0.0, le=1.0)
    p_bad_good: FiniteFloat = Field(ge=0.0, le=1.0)
    loss_good: FiniteFloat = Field(default=0.0, ge=0.0, le=1.0)
    loss_bad: FiniteFloat = Field(default=1.0, ge=0.0, le=1.0)


class LatencyRule(BaseModel):
    """Network model for the samples of `key_expr` in one direction at one site."""

    model_config = ConfigDict(extra="forbid")

    key_expr: str = "pleura/**"
    direction: Direction = "in"
    delay_ms: FiniteFloat = Field(default=0.0, ge=0.0)
    jitter_ms: FiniteFloat = Field(default=0.0, ge=0.0)
    jitter_distribution: Literal["uniform", "normal"] = "uniform"
    preserve_order: bool = True
    loss_pct: FiniteFloat = Field(default=0.0, ge=0.0, le=100.0)
    burst: GilbertElliott | None = None

    def is_identity(self) -> bool:
        return (
            self.delay_ms == 0.0
            and self.jitter_ms == 0.0
            and self.loss_pct == 0.0
            and self.burst is None
        )


class NetworkSettings(StreamMessage):
    """The injected-network rules in force at a site (first matching rule wins)."""

    SCHEMA: ClassVar[str] = "pleura.NetworkSettings"
    VERSION: ClassVar[str] = "1.0"
    HAS_BULK: ClassVar[bool] = True

    site: str
    seed: int = 0
    rules: list[LatencyRule] = Field(default_factory=list)
