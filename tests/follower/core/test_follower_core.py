"""FollowerCore wiring, the approach limiter and the quaternion helpers."""

from __future__ import annotations

import numpy as np
import pytest

from schemas import FollowerState
from services.follower.core.approach_limiter import ApproachLimiter, ApproachLimits
from services.follower.core.follower_core import FollowerCore
from services.follower.core.robot_interface import RobotInterface, RobotState
from services.follower.simulation.sim_robot import SimRobot
from services.geometry.so3 import from_matrix_array

from ..conftest import PROBE_LONGITUDINAL, SKIN, skin_point
from ..loops import ScriptedLeader

MS = 1_000_000
QUAT = from_matrix_array(PROBE_LONGITUDINAL)


class SensorlessArm:
    """A RobotInterface without a flange sensor, as an iiwa without an F/T sensor."""

    def __init__(self, sim: SimRobot):
        self.sim = sim
        self.n_joints = sim.n_joints
        self.control_period_s = sim.control_period_s

    def read_state(self) -> RobotState:
        state = self.sim.read_state()
        state.wrench = None
        return state

    def command_torque(self, tau):
        self.sim.command_torque(tau)

    def step(self):
        self.sim.step()


def test_sim_robot_and_a_sensorless_arm_are_robot_interfaces(sim):
    assert isinstance(sim, RobotInterface)
    assert isinstance(SensorlessArm(sim), RobotInterface)


def test_cycle_result_makes_a_valid_follower_state_with_the_echo(scene, model, q_touch):
    sim = SimRobot(scene, q0=q_touch)
    core = FollowerCore(sim, model, skin_distance=SKIN.distance)
    leader = ScriptedLeader()
    now = 10 * MS
    for _ in range(60):
        result = core.cycle(now, [(leader.command(now, skin_point(), QUAT), now)])
        now += MS
    state = FollowerState(epoch=5, seq=1, send_time_ns=now, **core.gate.echo(now),
                          **result.follower_state_fields())
    assert state.mode == "engaged" and state.echo_seq == leader.seq - 1
    assert state.echo_send_time_ns == leader.offset + now - MS
    assert len(state.q) == 7


def test_without_a_sensor_the_wrench_is_the_observer_estimate(scene, model, q_touch):
    sim = SimRobot(scene, q0=q_touch)
    arm = SensorlessArm(sim)
    core = FollowerCore(arm, model, skin_distance=SKIN.distance)
    leader = ScriptedLeader()
    target = skin_point() - 0.005 * SKIN.outward_normal
    now = 10 * MS
    for _ in range(600):
        result = core.cycle(now, [(leader.command(now, target, QUAT), now)])
        now += MS
    assert result.wrench is result.estimated_wrench
    np.testing.assert_allclose(result.wrench[:3], sim.skin_contact_force(), atol=0.1)
    assert -result.wrench[0] == pytest.approx(3.0, abs=0.2)


def test_the_reference_filter_slot_shapes_what_the_controller_tracks(scene, model, q_touch):
    offset = np.array([0.0, 0.004, 0.0])

    def shift(position, orientation, dynamics, now_ns):
        return position + offset, orientation

    sim = SimRobot(scene, q0=q_touch)
    core = FollowerCore(sim, model, reference_filter=shift, skin_distance=SKIN.distance)
    leader = ScriptedLeader()
    away = skin_point() + 0.01 * SKIN.outward_normal
    now = 10 * MS
    for _ in range(400):
        result = core.cycle(now, [(leader.command(now, away, QUAT), now)])
        now += MS
    np.testing.assert_allclose(result.constrained_position,
                               np.array(result.reference_position) + offset, atol=1e-6)
    assert result.tcp_position[1] == pytest.approx(offset[1], abs=5e-4)  # the arm follows


def test_approach_limiter_slows_only_the_approach_near_the_skin():
    limits = ApproachLimits()
    limiter = ApproachLimiter(np.zeros(3), (1.0, 0, 0, 0), limits)
    normal = np.array([-1.0, 0.0, 0.0])  # skin faces −x: +x is into the skin
    far = limiter.step(np.array([1.0, 0, 0]), (1.0, 0, 0, 0), skin_distance=0.2,
                       skin_normal=normal)[0]
    assert far[0] == pytest.approx(limits.free_speed * 1e-3)
    limiter.reset(np.zeros(3), (1.0, 0, 0, 0))
    touching = limiter.step(np.array([1.0, 0, 0]), (1.0, 0, 0, 0), 0.0, normal)[0]
    assert touching[0] == pytest.approx(limits.contact_speed * 1e-3)
    limiter.reset(np.zeros(3), (1.0, 0, 0, 0))
    halfway = limiter.step(np.array([1.0, 0, 0]), (1.0, 0, 0, 0), 0.025, normal)[0]
    assert halfway[0] == pytest.approx(0.5 * (limits.free_speed + limits.contact_speed) * 1e-3)
    limiter.reset(np.zeros(3), (1.0, 0, 0, 0))
    sliding = limiter.step(np.array([0.0, 1.0, 0]), (1.0, 0, 0, 0), 0.0, normal)[0]
    assert sliding[1] == pytest.approx(limits.free_speed * 1e-3)
    limiter.reset(np.zeros(3), (1.0, 0, 0, 0))
    leaving = limiter.step(np.array([-1.0, 0, 0]), (1.0, 0, 0, 0), 0.0, normal)[0]
    assert leaving[0] == pytest.approx(-limits.free_speed * 1e-3)
    limiter.reset(np.zeros(3), (1.0, 0, 0, 0))
    unknown_normal = limiter.step(np.array([0.0, 1.0, 0]), (1.0, 0, 0, 0), 0.0)[0]
    assert unknown_normal[1] == pytest.approx(limits.contact_speed * 1e-3)



def test_fixture_slot_passes_time_and_its_output_reaches_the_controller(scene, model, q_touch):
    from types import SimpleNamespace

    from services.follower.core.fixture_slot import FixtureSlot

    class PullBack:
        """Stands in for services.vf.VirtualFixtures: pulls the reference 3 mm back."""

        def __init__(self):
            self.times, self.inputs, self.resets, self.enabled = [], [], 0, True

        def step(self, ref_position, ref_orientation, t):
            self.times.append(t)
            self.inputs.append(ref_position)
            position = (ref_position[0] - 0.003, ref_position[1], ref_position[2])
            return SimpleNamespace(position=position, orientation=ref_orientation)

        def reset(self, position, orientation):
            self.resets += 1

    fixtures = PullBack()
    slot = FixtureSlot()
    slot.fixtures = fixtures
    sim = SimRobot(scene, q0=q_touch)
    core = FollowerCore(sim, model, reference_filter=slot, skin_distance=SKIN.distance)
    leader = ScriptedLeader()
    now = 10 * MS
    for _ in range(30):
        result = core.cycle(now, [(leader.command(now, skin_point(), QUAT), now)])
        now += MS
    assert fixtures.times[-1] == pytest.approx((now - MS) * 1e-9)
    assert slot.last.position[0] == pytest.approx(fixtures.inputs[-1][0] - 0.003)
    # The fixtures' output is what the controller tracks: nothing after them moves it.
    assert tuple(result.constrained_position) == pytest.approx(slot.last.position)
    slot.reset(result.tcp_position, result.tcp_orientation)
    assert fixtures.resets == 1
