"""Timing of one follower cycle on this machine: `measure_cycle(n) -> dict`.

Two figures, both p50/p99 over `n` cycles of a leader trajectory that presses the probe
onto the default chest at several points (so contacts are part of the load):
- `cycle_us_*` (wall clock) and `cycle_cpu_us_*` (this thread's CPU time, which leaves
  out preemption by other processes on a shared machine): the whole pure follower cycle
  (`FollowerCore.cycle`: safety gate, controller-input validation, approach limiter,
  dynamics, impedance law, momentum observer, MuJoCo step). Target p99 ≤ 300 µs (the
  Zenoh transport comes on top).
- `control_sim_us_*`: dynamics + impedance law + observer + MuJoCo step only.
Per-stage medians are included to show where the time goes.
"""

from __future__ import annotations

import gc
import math
import time

import numpy as np

from schemas import LeaderCommand
from services.exam.contact_force import impact_peak, quasi_static_peak
from services.follower.control.impedance_controller import CartesianImpedanceController
from services.follower.control.robot_model import RobotModel
from services.follower.control.wrench_estimator import MomentumObserver
from services.follower.core.follower_core import FollowerCore
from services.follower.core.workspace import HOME_JOINT_GUESS, HOME_POSITION, PROBE_FACING_PATIENT
from services.follower.simulation.sim_robot import SimRobot
from services.geometry.so3 import from_matrix_array

PRESS_POINTS = ((0.0, 0.0), (0.05, 0.06), (-0.05, 0.06), (0.05, -0.06), (-0.05, -0.06))
"""Patch (x, y) of the default chest where the trajectory presses (5 mm deep)."""
SEGMENT_S = 2.0


def press_trajectory(skin, t: float, start: np.ndarray) -> np.ndarray:
    """Reference at time t: from `start` to 15 mm above the first point in the first
    segment, then visit the points in turn, 2 s each: press 5 mm deep over 0.6 s, hold
    0.8 s, move to 15 mm above the next point over 0.6 s (cosine blends)."""
    if t < SEGMENT_S:
        first = skin.surface_point(*PRESS_POINTS[0]) + 0.015 * skin.outward_normal
        return start + _blend(t / SEGMENT_S) * (first - start)
    t -= SEGMENT_S
    k = int(t // SEGMENT_S) % len(PRESS_POINTS)
    phase = (t % SEGMENT_S) / SEGMENT_S
    x, y = PRESS_POINTS[k]
    surface = skin.surface_point(x, y)
    lifted = surface + 0.015 * skin.outward_normal
    pressed = surface - 0.005 * skin.outward_normal
    if phase < 0.7:
        return lifted + _blend(phase / 0.3) * (pressed - lifted)
    nx, ny = PRESS_POINTS[(k + 1) % len(PRESS_POINTS)]
    next_lifted = skin.surface_point(nx, ny) + 0.015 * skin.outward_normal
    return pressed + _blend((phase - 0.7) / 0.3) * (next_lifted - pressed)


def _blend(s: float) -> float:
    return 0.5 - 0.5 * math.cos(math.pi * min(max(s, 0.0), 1.0))


def _percentiles(samples_ns: list[int]) -> tuple[float, float]:
    arr = np.asarray(samples_ns, float) / 1e3
    return float(np.percentile(arr, 50)), float(np.percentile(arr, 99))


def measure_cycle(n: int = 5000, warmup: int = 300, disable_gc: bool = True) -> dict:
    """p50/p99 (µs) of the follower cycle and of its control + simulation part.

    `disable_gc`: a real-time loop runs with the cyclic collector off (gc.freeze/disable);
    measure it the same way.
    """
    was_enabled = gc.isenabled()
    if disable_gc:
        gc.disable()
    try:
        core_result = _measure_core(n, warmup)
        control_result = _measure_control_sim(n, warmup)
    finally:
        if disable_gc and was_enabled:
            gc.enable()
    return {"n": n, **core_result, **control_result}


def _setup() -> tuple[RobotModel, SimRobot, np.ndarray]:
    model = RobotModel()
    q_home = model.inverse_kinematics(HOME_POSITION, PROBE_FACING_PATIENT, HOME_JOINT_GUESS)
    return model, SimRobot(q0=q_home), model.tcp_pose(q_home)[0]


def _measure_core(n: int, warmup: int) -> dict:
    model, sim, start = _setup()
    skin = sim.scene.skin
    core = FollowerCore(sim, model, skin_distance=skin.distance, skin_normal=skin.normal_below)
    quat = from_matrix_array(PROBE_FACING_PATIENT)
    period_ns = 1_000_000
    samples, cpu, forces, modes = [], [], [], set()
    for k in range(n + warmup):
        now = (k + 1) * period_ns
        target = press_trajectory(skin, k * 1e-3, start)
        command = LeaderCommand(
            epoch=1,
            seq=k,
            send_time_ns=now,
            position=tuple(target.tolist()),
            orientation=quat,
            engaged=True,
            echo_send_time_ns=now - period_ns // 2,
        )
        c0 = time.thread_time_ns()
        t0 = time.perf_counter_ns()
        result = core.cycle(now, [(command, now)])
        t1 = time.perf_counter_ns()
        c1 = time.thread_time_ns()
        forces.append(sim.skin_contact_force())
        modes.add(result.mode)
        if k >= warmup:
            samples.append(t1 - t0)
            cpu.append(c1 - c0)
    p50, p99 = _percentiles(samples)
    cpu50, cpu99 = _percentiles(cpu)
    quasi = quasi_static_peak(np.asarray(forces))
    return {
        "cycle_us_p50": p50,
        "cycle_us_p99": p99,
        "cycle_cpu_us_p50": cpu50,
        "cycle_cpu_us_p99": cpu99,
        "max_force_n": impact_peak(np.asarray(forces)),
        "max_force_quasistatic_n": quasi,
        "modes": sorted(modes),
    }


def _measure_control_sim(n: int, warmup: int) -> dict:
    model, sim, start = _setup()
    skin = sim.scene.skin
    controller = CartesianImpedanceController.for_model(model)
    observer = MomentumObserver(model.n_joints)
    rotation = PROBE_FACING_PATIENT
    stages: dict[str, list[int]] = {"control_sim": [], "dynamics": [], "impedance": [], "step": []}
    for k in range(n + warmup):
        reference = press_trajectory(skin, k * 1e-3, start)
        t0 = time.perf_counter_ns()
        state = sim.read_state()
        dynamics = model.compute(state.q, state.dq)
        t1 = time.perf_counter_ns()
        out = controller.compute(dynamics, reference, rotation)
        observer.update(dynamics, out.torque)
        observer.tcp_wrench(dynamics)
        t2 = time.perf_counter_ns()
        sim.command_torque(out.torque)
        sim.step()
        t3 = time.perf_counter_ns()
        if k >= warmup:
            stages["control_sim"].append(t3 - t0)
            stages["dynamics"].append(t1 - t0)
            stages["impedance"].append(t2 - t1)
            stages["step"].append(t3 - t2)
    c50, c99 = _percentiles(stages.pop("control_sim"))
    return {
        "control_sim_us_p50": c50,
        "control_sim_us_p99": c99,
        **{f"{name}_us_p50": _percentiles(v)[0] for name, v in stages.items()},
    }


if __name__ == "__main__":
    import json

    print(json.dumps(measure_cycle()))
