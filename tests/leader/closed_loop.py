"""A virtual operator, a force renderer and the toy follower in one 1 kHz loop, recorded."""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from services.leader.force_rendering import ForceRenderer
from services.leader.operator_belief import PATIENT_LEFT, OperatorBelief
from services.leader.operator_profile import OperatorProfile
from services.leader.virtual_operator import VirtualOperator

from .toy_follower import ToyFollower

NORMAL = np.array([0.8, -0.15, -0.58]) / np.linalg.norm([0.8, -0.15, -0.58])
POINT = np.array([0.95, 0.09, 0.35])
START_TCP = POINT - 0.08 * NORMAL + np.array([0.0, 0.02, 0.02])
START_Q = (0.7071067811865476, 0.0, 0.7071067811865476, 0.0)
NO_VF = SimpleNamespace(
    position_active=False,
    orientation_active=False,
    orientation_error=(0.0, 0.0, 0.0),
    cue_amplitude_n=0.45,
    cue_frequency_hz=80.0,
    cue_torque_gain=0.2,
)


def rib_direction() -> np.ndarray:
    left = np.array(PATIENT_LEFT)
    x = left - (left @ NORMAL) * NORMAL
    return x / np.linalg.norm(x)


def toy_follower(**kwargs) -> ToyFollower:
    return ToyFollower(
        POINT, NORMAL.copy(), rib_direction(), START_TCP.copy(), np.array(START_Q), **kwargs
    )


def operator(profile: OperatorProfile, seed: int = 1, belief_seed: int = 3) -> VirtualOperator:
    belief = OperatorBelief.baseline({"p": (POINT, NORMAL)}, profile, seed=belief_seed)
    return VirtualOperator(belief, profile, seed=seed)


@dataclass
class Trace:
    t: list[float] = field(default_factory=list)
    state: list[str] = field(default_factory=list)
    force: list[float] = field(default_factory=list)
    reference: list[tuple] = field(default_factory=list)
    tcp: list[np.ndarray] = field(default_factory=list)
    valid: list[bool] = field(default_factory=list)

    def arrays(self, name: str) -> np.ndarray:
        return np.asarray(getattr(self, name))


def run(
    op: VirtualOperator,
    follower: ToyFollower,
    seconds: float,
    renderer: ForceRenderer | None = None,
    frames=None,
    start_ms: int = 0,
    trace: Trace | None = None,
) -> Trace:
    """`frames(follower) -> frame` replaces the toy's own image (every 40 ms)."""
    renderer = renderer or ForceRenderer()
    trace = trace or Trace()
    valid = False
    for k in range(start_ms, start_ms + int(seconds * 1000)):
        t = k * 1_000_000
        reading = op.read(t)
        state = follower.step(reading.position, reading.orientation)
        renderer.on_state(state, t)
        renderer.on_vf(NO_VF, t)
        op.observe_state(state.tcp_position, state.tcp_orientation, state.wrench)
        if k % 40 == 0:
            frame = follower.ultrasound() if frames is None else frames(follower)
            valid = bool(frame.valid)
            op.observe_ultrasound(frame)
        op.render(renderer.wrench(t), t)
        trace.t.append(k / 1000)
        trace.state.append(op.state)
        trace.force.append(follower.force_n)
        trace.reference.append(reading.position)
        trace.tcp.append(follower.tcp_position.copy())
        trace.valid.append(valid)
    return trace
