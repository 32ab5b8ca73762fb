"""Closed-loop helpers: the controller (or the whole FollowerCore) against SimRobot."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from schemas import LeaderCommand
from services.follower.control.impedance_controller import CartesianImpedanceController
from services.follower.control.robot_model import RobotModel
from services.follower.control.wrench_estimator import MomentumObserver
from services.follower.simulation.sim_robot import SimRobot


def run_impedance(
    sim: SimRobot,
    model: RobotModel,
    controller: CartesianImpedanceController,
    reference: Callable[[int], tuple[np.ndarray, np.ndarray]],
    cycles: int,
    observer: MomentumObserver | None = None,
) -> dict[str, np.ndarray]:
    """Run `cycles` control periods; record TCP pose, contact force, sensor/observer wrench."""
    tcp, contact, sensor, estimate, indentation = [], [], [], [], []
    for k in range(cycles):
        state = sim.read_state()
        dynamics = model.compute(state.q, state.dq)
        position, rotation = reference(k)
        out = controller.compute(dynamics, position, rotation)
        if observer is not None:
            observer.update(dynamics, out.torque)
            estimate.append(observer.tcp_wrench(dynamics))
        sim.command_torque(out.torque)
        sim.step()
        tcp.append(np.concatenate([dynamics.tcp_position, dynamics.tcp_rotation[:, 2]]))
        contact.append(sim.skin_contact_force())
        sensor.append(state.wrench)
        indentation.append(sim.skin_indentation())
    record = {
        "tcp": np.array(tcp),
        "contact": np.array(contact),
        "sensor": np.array(sensor),
        "indentation": np.array(indentation),
    }
    if estimate:
        record["estimate"] = np.array(estimate)
    return record


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Causal mean over `window` samples (the 50 ms quasi-static force at 1 kHz: 50)."""
    values = np.asarray(values, float)
    kernel = np.ones(window) / window
    if values.ndim == 1:
        return np.convolve(values, kernel, mode="valid")
    return np.stack([np.convolve(values[:, i], kernel, mode="valid")
                     for i in range(values.shape[1])], axis=1)


class ScriptedLeader:
    """Scripted leader: one command per call, on its own (unsynchronised) clock."""

    def __init__(self, epoch: int = 11, clock_offset_ns: int = 123_456_789_000):
        self.epoch, self.seq, self.offset = epoch, 0, clock_offset_ns

    def command(self, now_ns, position=(0.85, 0.0, 0.40), orientation=(1.0, 0.0, 0.0, 0.0),
                engaged=True, construct=False):
        fields = dict(epoch=self.epoch, seq=self.seq, send_time_ns=now_ns + self.offset,
                      position=tuple(position), orientation=tuple(orientation),
                      engaged=engaged, echo_send_time_ns=now_ns - 2_000_000, echo_age_ns=0)
        self.seq += 1
        if construct:  # bypasses pydantic, as a fast-path decoder or a bug might
            return LeaderCommand.model_construct(**fields)
        return LeaderCommand(**fields)
