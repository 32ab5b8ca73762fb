"""Every safety rule in closed loop: FollowerCore on the simulated arm pressing the skin.

Each scenario first presses the probe 5 mm into the sternum (about 3 N) through the whole
pipeline (gate, validation, approach limiter, impedance), then applies its event. In all of
them the quasi-static contact force (50 ms mean) stays within 10 N per axis; impact peaks
(1 ms samples) are printed for the report.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from services.follower.core.follower_core import FollowerCore, FollowerCoreConfig
from services.follower.core.reference_validation import ReferenceLimits
from services.follower.core.safety_gate import SafetyConfig
from services.follower.core.workspace import WorkspaceBox
from services.follower.simulation.sim_robot import SimRobot
from services.geometry.so3 import from_matrix_array

from ..conftest import PROBE_LONGITUDINAL, SKIN, skin_point
from ..loops import ScriptedLeader, moving_average

MS = 1_000_000
QUAT = from_matrix_array(PROBE_LONGITUDINAL)
PRESS_CYCLES = 450
LIMIT_N = 10.0


def press_target(depth_m: float) -> np.ndarray:
    return skin_point() - depth_m * SKIN.outward_normal


class Scenario:
    def __init__(self, scene, model, q_touch, config=None, reference_filter=None,
                 with_normal=False):
        self.sim = SimRobot(scene, q0=q_touch)
        kwargs = {} if reference_filter is None else {"reference_filter": reference_filter}
        if with_normal:
            kwargs["skin_normal"] = SKIN.normal_below
        self.core = FollowerCore(self.sim, model, config, skin_distance=SKIN.distance,
                                 **kwargs)
        self.leader = ScriptedLeader()
        self.now = 1_000 * MS
        self.forces, self.modes, self.transitions = [], [], []

    def cycle(self, command=None, estop=False):
        commands = [] if command is None else [(command, self.now)]
        result = self.core.cycle(self.now, commands, estop)
        self.forces.append(self.sim.skin_contact_force())
        self.modes.append(result.mode)
        self.transitions += [(t.reason, t.mode) for t in result.transitions]
        self.now += MS
        return result

    def stream(self, cycles, position, **kwargs):
        for _ in range(cycles):
            self.cycle(self.leader.command(self.now, position, QUAT, **kwargs))

    def silence(self, cycles, estop=False):
        for _ in range(cycles):
            self.cycle(estop=estop)

    def press(self):
        self.stream(PRESS_CYCLES, press_target(0.005))
        assert self.modes[-1] == "engaged"
        assert -self.forces[-1][0] == pytest.approx(3.0, abs=0.6)

    def force_now(self) -> float:
        return float(-np.mean(self.forces[-20:], axis=0)[0])

    def check_force(self, name: str):
        forces = np.array(self.forces)
        quasi_static = np.abs(moving_average(forces, 50)).max(axis=0)
        peak = np.abs(forces).max(axis=0)
        print(f"{name}: quasi-static max {np.round(quasi_static, 2)} N, "
              f"impact peak {np.round(peak, 2)} N")
        assert np.all(quasi_static <= LIMIT_N)


@pytest.fixture
def scenario(scene, model, q_touch):
    return Scenario(scene, model, q_touch)


def test_killed_leader_holds_then_retracts_and_unloads(scenario):
    scenario.press()
    scenario.silence(900)
    assert [m for _, m in scenario.transitions] == ["engaged", "hold", "retract"]
    hold_at = scenario.modes.index("hold") - PRESS_CYCLES
    assert 19 <= hold_at <= 22  # 20 ms timeout
    assert scenario.force_now() < 0.3  # 5 mm back along −z of the tool: off the skin
    scenario.check_force("killed leader")


def test_stale_commands_hold_then_resume(scenario):
    scenario.press()
    scenario.silence(30)
    assert scenario.modes[-1] == "hold"
    held_force = scenario.force_now()
    scenario.stream(300, press_target(0.005))
    assert scenario.transitions[-1] == ("resumed", "engaged")
    assert abs(held_force - 3.0) < 0.6
    scenario.check_force("stale")


def test_nan_commands_are_rejected_and_motion_continues(scenario):
    scenario.press()
    for _ in range(10):
        nan = scenario.leader.command(scenario.now, (math.nan, 0.0, 0.4), QUAT,
                                      construct=True)
        scenario.cycle(nan)
    scenario.stream(50, press_target(0.005))
    assert scenario.core.gate.rejections["non_finite"] == 10
    assert set(scenario.modes[PRESS_CYCLES:]) == {"engaged"}
    assert scenario.force_now() == pytest.approx(3.0, abs=0.6)
    scenario.check_force("NaN")


def test_jumps_are_rejected_or_rate_limited_and_the_press_saturates(scenario):
    scenario.press()
    scenario.cycle(scenario.leader.command(scenario.now, press_target(0.09), QUAT))
    assert scenario.core.gate.rejections["jump"] == 1
    scenario.stream(900, press_target(0.04))  # 35 mm jump: approached, force-limited
    assert scenario.core.gate.rejections["jump"] == 1
    assert scenario.force_now() == pytest.approx(LIMIT_N, abs=0.3)
    scenario.check_force("jump")


def test_out_of_workspace_reference_is_clamped(scene, model, q_touch):
    box_x = float(skin_point()[0]) + 0.008  # at most 8 mm into the sternum
    limits = ReferenceLimits(workspace=WorkspaceBox(upper=(box_x, 0.35, 0.8)))
    config = FollowerCoreConfig(safety=replace(SafetyConfig(), reference=limits))
    run = Scenario(scene, model, q_touch, config)
    run.press()
    run.stream(900, press_target(0.04))
    assert run.core.gate.clamped > 0
    assert run.force_now() == pytest.approx(600.0 * 0.008, rel=0.05)  # series stiffness
    run.check_force("out of workspace")


def test_new_epoch_holds_then_re_engages(scenario):
    scenario.press()
    scenario.leader = ScriptedLeader(epoch=99)
    scenario.stream(120, press_target(0.005))
    reasons = [r for r, _ in scenario.transitions]
    assert reasons == ["engage", "new_epoch", "resumed"]
    assert scenario.modes[-1] == "engaged"
    scenario.check_force("new epoch")


def test_estop_stops_at_once_and_releases_to_idle(scenario):
    scenario.press()
    position_at_stop = scenario.sim.tcp_pose()[0].copy()
    for _ in range(300):
        scenario.cycle(scenario.leader.command(scenario.now, press_target(0.02), QUAT),
                       estop=True)
    assert set(scenario.modes[PRESS_CYCLES:]) == {"estop"}
    moved = np.linalg.norm(scenario.sim.tcp_pose()[0] - position_at_stop)
    assert moved < 0.003  # backs off as the skin unloads, never further in
    assert scenario.force_now() < 2.0  # 3 N → 600 N/m × 2 mm indentation at the stop
    scenario.stream(10, press_target(0.005))
    assert ("estop_released", "idle") in scenario.transitions
    scenario.check_force("e-stop")


def test_controller_input_validation_catches_what_the_filter_produces(
    scene, model, q_touch
):
    broken = {"on": False}

    def reference_filter(position, orientation, dynamics, now_ns):
        return (np.full(3, math.nan), orientation) if broken["on"] else (position, orientation)

    run = Scenario(scene, model, q_touch, reference_filter=reference_filter)
    run.press()
    reference = run.core.validator.position
    broken["on"] = True
    run.stream(40, press_target(0.005))
    assert run.core.validator.rejections["non_finite"] >= 20
    assert run.core.validator.position == reference  # the last safe one reached the arm
    assert ("controller_input_non_finite", "fault") in run.transitions
    assert run.modes[-1] == "fault"
    run.check_force("filter NaN")


def test_sliding_along_the_skin_keeps_the_force_bounded(scene, model, q_touch):
    """With the skin normal known, sliding 3 cm along the chest 5 mm deep is not slowed to
    the approach speed, and the pressing force stays bounded."""
    run = Scenario(scene, model, q_touch, with_normal=True)
    run.press()
    for k in range(700):
        lateral = 0.03 * min(k / 300, 1.0)
        target = SKIN.surface_point(-lateral, 0.0) - 0.005 * SKIN.outward_normal
        run.cycle(run.leader.command(run.now, target, QUAT))
    # patch x = −base y. At the 2 cm/s approach speed 0.7 s would cover at most 14 mm;
    # friction (0.2 × 3 N) and the slowest impedance mode (6 rad/s) leave < 2.5 mm behind
    assert run.sim.tcp_pose()[0][1] == pytest.approx(0.03, abs=0.0025)
    assert 1.5 < run.force_now() < 4.5
    run.check_force("sliding")
