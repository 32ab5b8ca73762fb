"""The design of a study: which trials, paired how. Pure: no I/O.

Trials are patients × profiles × seeds × conditions. The seed is the virtual operator's (and
every site's) seed; trials that differ only by condition share it, so each (patient, profile,
seed) is one *pair*, the unit the paired statistics compare.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

CONDITIONS = {"baseline": "off", "vf": "on"}
"""Condition name → the follower's and the leader's --vf."""
PROFILES = ("naive", "expert")


@dataclass(frozen=True)
class Trial:
    trial_id: str
    patient: str
    condition: str
    profile: str
    seed: int

    @property
    def pair_id(self) -> str:
        return f"{self.patient}-{self.profile}-s{self.seed}"

    @property
    def vf(self) -> str:
        return CONDITIONS[self.condition]

    def as_dict(self) -> dict:
        return {**asdict(self), "pair_id": self.pair_id, "vf": self.vf}


@dataclass(frozen=True)
class StudyDesign:
    patients: tuple[str, ...]
    conditions: tuple[str, ...] = ("baseline", "vf")
    profiles: tuple[str, ...] = ("expert",)
    seeds: tuple[int, ...] = (1,)
    points: tuple[str, ...] = ()
    rib_offset_mm: float = 0.0
    tube_lambda: float | None = None
    delay: str | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for c in self.conditions:
            if c not in CONDITIONS:
                raise ValueError(f"unknown condition {c!r}; use {', '.join(CONDITIONS)}")
        if not self.patients or not self.conditions or not self.profiles or not self.seeds:
            raise ValueError("a study needs at least one patient, condition, profile and seed")
        for name, values in (
            ("patients", self.patients),
            ("conditions", self.conditions),
            ("profiles", self.profiles),
            ("seeds", self.seeds),
        ):
            if len(set(values)) != len(values):
                raise ValueError(f"--{name}: a value is named twice")

    def trials(self) -> list[Trial]:
        """Every trial, conditions of one pair next to each other (alternating their order
        between pairs, so neither condition always runs first on a warm machine)."""
        out = []
        pair_index = 0
        for patient in self.patients:
            for profile in self.profiles:
                for seed in self.seeds:
                    order = self.conditions if pair_index % 2 == 0 else self.conditions[::-1]
                    for condition in order:
                        tid = f"{patient}-{profile}-s{seed}-{condition}"
                        out.append(Trial(tid, patient, condition, profile, seed))
                    pair_index += 1
        return out

    def as_dict(self) -> dict:
        return {
            "patients": list(self.patients),
            "conditions": list(self.conditions),
            "profiles": list(self.profiles),
            "seeds": list(self.seeds),
            "points": list(self.points),
            "rib_offset_mm": self.rib_offset_mm,
            "tube_lambda": self.tube_lambda,
            "delay": self.delay,
            **self.extra,
        }


def patient_names(n: int, prefix: str = "study-p") -> tuple[str, ...]:
    if n < 1:
        raise ValueError("--patients: at least one")
    return tuple(f"{prefix}{i}" for i in range(1, n + 1))


def patient_seed(name: str) -> int:
    """The synthesis seed of a study patient: its number (study-p3 → 3), so the cohort is
    the same on every machine."""
    digits = "".join(ch for ch in name if ch.isdigit())
    return int(digits) if digits else 0
