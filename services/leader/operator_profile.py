"""The skill parameters of a virtual operator, with two presets: "naive" and "expert".

The presets are set from what is known about people and the task, not tuned to any outcome:

- Hand impedance. A hand holding a stylus has an apparent mass of about 1 kg and an endpoint
  stiffness of a few hundred N/m (relaxed grip to firm grasp); people new to a task co-contract
  and are stiffer (naive 400 N/m, expert 250 N/m). Damping gives a damping ratio of about 0.7,
  b = 1.4 √(k m). Wrist rotational stiffness of 1–3 N·m/rad around a 0.004 kg·m² grip.
- Tremor. Physiological tremor is 8–12 Hz, 0.1–0.3 mm; it grows with stress and unfamiliarity
  (naive 0.2 mm RMS, expert 0.1 mm). Drift: a hand meant to stay still wanders by millimetres
  over seconds (naive 2.5 mm, expert 1 mm, both with a 5 s time constant).
- Belief (see `operator_belief`). Baseline: the exam points judged from 2D camera views, without
  palpation: an intercostal space is 1.5–2.5 cm tall and the mid-clavicular line is estimated
  by eye, so a novice is off by about half a space (12 mm per tangent axis), an expert, who
  counts spaces from landmarks, by about a quarter (6 mm); the skin normal is judged within
  2–4° per axis (the probe face seating on the skin shows which way it rocks), the rib
  direction within 9–17° (the ribs are not seen). Anatomy view: the model's points and normals
  are shown and the error is only that of aiming at a displayed pose (1.5–3 mm, 1–2°).
- Reaching. Mean hand speeds for careful tool placement 5–8 cm/s, slower for novices; descent
  toward the skin 1–1.5 cm/s from a 4 cm standoff (more than three times the baseline depth
  error, so the approach does not touch the skin).
- Contact. Lung ultrasound is done with a light to moderate probe force, about 2–8 N; the
  expert presses 5 N, the novice more timidly 4 N, both holding it within about 1 N by feel.
- Image search. A visual reaction and judgement of about 0.4 s (expert) and 0.8 s (novice)
  before acting on a bad image; a partly shadowed line is seen as tilted from 6° (expert) or 9°
  (novice); sweeps across the ribs grow to half an intercostal space
  (expert 10 mm) or more (novice 15 mm); turns about the probe's axis reach ±0.4 rad (23°, the
  ribs at the mid-clavicular line run 20–35° off the transverse plane); the novice sweeps,
  turns and rocks more slowly.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from services.leader.hand_model import HandImpedance


@dataclass(frozen=True)
class BeliefError:
    """1σ errors of where the operator believes an exam point is."""

    position_sigma_m: float
    """Per axis of the skin's tangent plane."""
    depth_sigma_m: float
    """Along the skin normal."""
    tilt_sigma_rad: float
    """Of the skin normal (the probe's believed z)."""
    rib_direction_sigma_rad: float
    """Of the rib direction (the probe's believed x), about the normal."""


_EXPERT_HAND = HandImpedance(
    mass_kg=1.0,
    stiffness_n_per_m=250.0,
    damping_ns_per_m=22.0,
    inertia_kgm2=0.004,
    rot_stiffness_nm_per_rad=1.5,
    rot_damping_nms_per_rad=0.11,
)


@dataclass(frozen=True)
class OperatorProfile:
    """Defaults: the expert preset."""

    name: str = "expert"
    hand: HandImpedance = _EXPERT_HAND
    tremor_rms_m: float = 0.0001
    tremor_band_hz: tuple[float, float] = (8.0, 12.0)
    drift_std_m: float = 0.001
    drift_time_constant_s: float = 5.0
    baseline_error: BeliefError = BeliefError(0.006, 0.005, 0.035, 0.15)
    anatomy_error: BeliefError = BeliefError(0.0015, 0.003, 0.02, 0.05)
    min_belief_error_m: float = 0.0005
    """No belief is closer to its source than this (never the point exactly)."""
    reach_speed_m_s: float = 0.08
    reach_angular_speed_rad_s: float = 0.6
    standoff_m: float = 0.04
    descend_speed_m_s: float = 0.015
    target_force_n: float = 5.0
    force_tolerance_n: float = 1.0
    force_gain_m_s_per_n: float = 0.006
    """Press speed per newton of force error while in contact."""
    max_press_speed_m_s: float = 0.01
    contact_threshold_n: float = 0.5
    settle_s: float = 0.5
    """Force within tolerance this long before the press counts as held."""
    max_press_depth_m: float = 0.04
    """Deepest the intent goes past the believed skin point."""
    reaction_s: float = 0.4
    visible_fraction_needed: float = 0.8
    tilt_noticed_rad: float = 0.1
    """A partly shadowed line tilted by this much is seen as tilted (6°)."""
    sweep_amplitude_min_m: float = 0.002
    sweep_amplitude_max_m: float = 0.010
    sweep_period_s: float = 1.5
    sweep_cycles: int = 3
    """Cycles over which the sweep grows from its least to its largest amplitude."""
    rotate_amplitude_rad: float = 0.4
    """How far either way the probe is turned about its axis to align with the space."""
    rotate_period_s: float = 4.0
    tilt_rate_per_s: float = 1.0
    """Rotation speed per radian of image tilt while correcting it."""
    max_tilt_correction_rad: float = 0.35
    search_patience_s: float = 6.0
    """Sliding this long without a valid image: back to the best place, turn, slide again."""
    retract_distance_m: float = 0.06

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> OperatorProfile:
        """Fields over a preset: {"base": "naive", "target_force_n": 3.5, "hand": {...}}.
        Without "base" the expert preset is the base. Unknown keys are an error."""
        data = dict(data)
        base = preset(data.pop("base", "expert"))
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown operator profile fields: {sorted(unknown)}")
        changes: dict[str, Any] = {}
        for key, value in data.items():
            current = getattr(base, key)
            if isinstance(current, HandImpedance | BeliefError):
                value = dataclasses.replace(current, **value)
            elif isinstance(current, tuple):
                value = tuple(float(v) for v in value)
            changes[key] = value
        return dataclasses.replace(base, **changes)

    @classmethod
    def from_json(cls, text: str) -> OperatorProfile:
        return cls.from_dict(json.loads(text))


def _naive() -> OperatorProfile:
    return OperatorProfile(
        name="naive",
        hand=HandImpedance(
            mass_kg=1.0,
            stiffness_n_per_m=400.0,
            damping_ns_per_m=28.0,
            inertia_kgm2=0.004,
            rot_stiffness_nm_per_rad=2.5,
            rot_damping_nms_per_rad=0.14,
        ),
        tremor_rms_m=0.0002,
        drift_std_m=0.0025,
        baseline_error=BeliefError(0.012, 0.008, 0.07, 0.30),
        anatomy_error=BeliefError(0.003, 0.005, 0.035, 0.09),
        reach_speed_m_s=0.05,
        reach_angular_speed_rad_s=0.4,
        descend_speed_m_s=0.010,
        target_force_n=4.0,
        force_gain_m_s_per_n=0.004,
        settle_s=0.8,
        reaction_s=0.8,
        tilt_noticed_rad=0.15,
        sweep_amplitude_max_m=0.015,
        sweep_period_s=2.5,
        rotate_period_s=6.0,
        tilt_rate_per_s=0.5,
        search_patience_s=10.0,
    )


PRESETS = ("expert", "naive")


def preset(name: str) -> OperatorProfile:
    if name == "expert":
        return OperatorProfile()
    if name == "naive":
        return _naive()
    raise ValueError(f"unknown operator preset {name!r}: one of {', '.join(PRESETS)}")


def load_profile(spec: str | Path) -> OperatorProfile:
    """A preset name, or a JSON file of fields over a preset (see `from_dict`)."""
    if str(spec) in PRESETS:
        return preset(str(spec))
    return OperatorProfile.from_json(Path(spec).read_text())
