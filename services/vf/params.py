"""Virtual-fixture parameters: the paper's values and the authors' implementation values.

Speeds and rates are given per second, not per cycle, so that the behaviour does not change
with the loop rate; the comments give the per-cycle value at the nominal 1 kHz.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class VFParams:
    """All tunables of the fixtures. Defaults: DESIGN.md (paper + authors' implementation)."""

    # --- probe and position fixture -------------------------------------------------------
    probe_radius_m: float = 0.002
    """Probe modelled as a sphere of this radius around the TCP (authors: 2 mm)."""
    max_speed_free_mps: float = 0.16
    """Step bound while no constraint is active: 0.16 mm per cycle at 1 kHz (authors)."""
    max_speed_near_skin_mps: float = 0.08
    """Step bound within `near_skin_distance_m` of the skin (authors: "slower"; 0.08 is ours)."""
    max_speed_constrained_mps: float = 0.03
    """Step bound while a position constraint was active last cycle: 0.03 mm per cycle."""
    near_skin_distance_m: float = 0.05
    max_dt_s: float = 0.002
    """Largest time step honoured in one call; the look-up sphere is sized from it."""
    nominal_dt_s: float = 0.001
    lookup_margin_m: float = 0.0001
    """Added to probe radius + largest step to give the triangle look-up radius."""
    recovery_depth_m: float = 0.00003
    """Penetration beyond this (one constrained step) switches to the inside-tube policy."""
    escape_cone_rad: float = 0.1
    """Inside a tube near its surface, steps must lie within 90° − this of the outward
    direction (exact there): penetration strictly decreases, never a trap."""
    escape_cone_deep_rad: float = 0.8
    """Likewise deep inside, where the outward direction comes from the coarse voxel map."""
    max_rows: int = 32
    """Fixed size of the constraint block (OSQP is set up once with it; rows padded)."""
    index_cell_m: float = 0.003
    """Cell of the uniform triangle grid."""
    interior_voxel_m: float = 0.002
    """Voxel of the deep-inside map; its half diagonal (1.7 mm) must stay below the probe
    radius, so that wherever no triangle is near, the voxel centre is on the same side."""

    # --- orientation fixture -------------------------------------------------------------
    cone_half_angles_rad: tuple[float, float, float] = (0.4, 0.4, 0.4)
    gamma_per_s: float = 10.0
    """Linear class-K gain as a rate: 0.01 per cycle at 1 kHz (paper)."""
    max_angular_speed_radps: float = 2.0
    """Bound on |u| (0.002 rad per cycle) so the linearisation of the cones holds (ours)."""

    # --- ideal frame ----------------------------------------------------------------------
    skin_neighbourhood_faces: int = 30
    skin_cell_m: float = 0.01
    """Lattice of precomputed skin-neighbourhood means, interpolated per cycle."""
    slerp_step: float = 0.1
    """Slerp filter step per nominal cycle (paper: 0.1), converted to a rate internally."""
    ideal_frame_refresh_m: float = 0.0005
    """Reuse the skin query while the TCP moved less than this (0: every cycle); the 30-face
    means vary over centimetres, and the Slerp filter follows anyway."""

    # --- cues -----------------------------------------------------------------------------
    cue_amplitude_n: float = 0.45
    cue_frequency_hz: float = 80.0
    cue_torque_gain: float = 0.2

    def __post_init__(self) -> None:
        if self.interior_voxel_m * 3**0.5 / 2 >= self.probe_radius_m:
            raise ValueError("interior_voxel_m too coarse for the probe radius")
        if self.recovery_depth_m > self.max_speed_free_mps * self.max_dt_s:
            raise ValueError("recovery_depth_m must not exceed the largest step")
        if not 0.0 < self.slerp_step < 1.0:
            raise ValueError("slerp_step must lie in (0, 1)")

    @property
    def lookup_radius_m(self) -> float:
        """Everything the probe sphere can touch in one honoured step (Li et al. 2020)."""
        return self.probe_radius_m + self.max_speed_free_mps * self.max_dt_s + self.lookup_margin_m
