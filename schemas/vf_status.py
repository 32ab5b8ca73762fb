"""Virtual-fixture status, every cycle: which constraints are active and the cue inputs."""

from __future__ import annotations

from typing import ClassVar

from pydantic import Field

from schemas.base import FiniteFloat, Quat, StreamMessage, Vec3


class VFStatus(StreamMessage):
    """Activations and cue parameters; the leader synthesises the 80 Hz wave from them.

    `active_ribs` are rib ids (side * 100 + rib number, side 1 = right, 2 = left);
    `active_cones` are the cone axes (0 = x, 1 = y, 2 = z) whose constraint is active.
    `orientation_error` is ω_err, the axis-angle vector from the operator's reference to the
    constrained orientation (base frame, rad). `ideal_orientation` (w, x, y, z) is the
    Slerp-filtered ideal probe frame R^c the cones open about; None until the skin was in
    reach (added in 1.1). `sim_time_ns` is set on the lockstep clock only (added in 1.2).
    """

    SCHEMA: ClassVar[str] = "pleura.VFStatus"
    VERSION: ClassVar[str] = "1.2"
    SIM_TIMED: ClassVar[bool] = True

    enabled: bool = False
    position_active: bool = False
    orientation_active: bool = False
    active_ribs: list[int] = Field(default_factory=list)
    active_cones: list[int] = Field(default_factory=list)
    constraint_rows: int = 0
    orientation_error: Vec3 = (0.0, 0.0, 0.0)
    position_error: Vec3 = (0.0, 0.0, 0.0)
    inside_tube: bool = False
    cue_amplitude_n: FiniteFloat = 0.45
    cue_frequency_hz: FiniteFloat = 80.0
    cue_torque_gain: FiniteFloat = 0.2
    solver: str = ""
    solve_us: FiniteFloat = 0.0
    failed_solves: int = 0
    model_id: str = ""
    ideal_orientation: Quat | None = None
    sim_time_ns: int | None = None
