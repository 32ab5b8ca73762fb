"""The virtual operator: its hand yields to rendered forces; in a closed loop with a toy
follower it reaches the point, presses to its target force and holds, sweeps across the ribs
on shadowed images, corrects a tilted image, retracts; all reproducible from its seed."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from services.geometry import so3
from services.leader.force_rendering import ForceRenderer, RenderingParams
from services.leader.operator_belief import OperatorBelief
from services.leader.operator_profile import preset
from services.leader.virtual_operator import VirtualOperator
from services.leader.workspace_mapping import WorkspaceMapping

from .closed_loop import NORMAL, POINT, START_Q, START_TCP, Trace, operator, run, toy_follower

MS = 1_000_000


def still(profile):
    """No tremor, no drift: what is left is the hand's mechanics."""
    return dataclasses.replace(profile, tremor_rms_m=0.0, drift_std_m=0.0)


@pytest.mark.parametrize("view", [(1.0, 0.0, 0.0, 0.0), so3.exp((0.0, 0.0, 1.2))])
def test_the_operators_hand_yields_to_a_rendered_force(view):
    profile = still(preset("expert"))
    belief = OperatorBelief.baseline({"p": (POINT, NORMAL)}, profile, seed=0)
    op = VirtualOperator(belief, profile, mapping=WorkspaceMapping(view_rotation=view))
    op.align(tuple(START_TCP), START_Q)
    force = np.array([3.0, 0.0, -1.5])
    for k in range(3000):
        reading = op.read(k * MS)
        op.render((*force, 0.0, 0.0, 0.0), k * MS)
    moved = np.array(reading.position) - START_TCP
    np.testing.assert_allclose(moved, force / profile.hand.stiffness_n_per_m, atol=2e-5)
    assert op.state == "idle" and reading.engaged


def test_a_rendered_torque_turns_the_hand_toward_it():
    profile = still(preset("expert"))
    belief = OperatorBelief.baseline({"p": (POINT, NORMAL)}, profile, seed=0)
    op = VirtualOperator(belief, profile)
    op.align(tuple(START_TCP), START_Q)
    torque = np.array([0.0, 0.0, 0.06])  # e.g. T_c = 0.2 ω_err with ω_err 0.3 rad about z
    for k in range(3000):
        reading = op.read(k * MS)
        op.render((0.0, 0.0, 0.0, *torque), k * MS)
    turn = so3.log(so3.compose(reading.orientation, so3.inverse(START_Q)))
    np.testing.assert_allclose(turn, torque / profile.hand.rot_stiffness_nm_per_rad, atol=1e-4)


@pytest.fixture(scope="module")
def pressed():
    """An expert on the toy follower: 12 s to reach, press and hold, then a retract."""
    op = operator(preset("expert"))
    follower = toy_follower()
    op.align(tuple(follower.tcp_position), tuple(follower.tcp_orientation))
    op.start_point("p")
    renderer = ForceRenderer()
    trace = run(op, follower, 12.0, renderer)
    held = SimpleNamespace(state=op.state, tcp=follower.tcp_position.copy())
    op.retract()
    after = run(op, follower, 3.0, renderer, start_ms=12000)
    return SimpleNamespace(op=op, trace=trace, held=held, after=after, follower=follower)


def test_the_operator_reaches_the_point_presses_to_its_target_force_and_holds(pressed):
    trace, profile = pressed.trace, pressed.op.profile
    states = trace.state
    order = [s for i, s in enumerate(states) if i == 0 or states[i - 1] != s]
    assert order[:3] == ["approach", "descend", "hold"]
    force = trace.arrays("force")
    last = force[-3000:]
    assert np.abs(last.mean() - profile.target_force_n) < 0.5
    assert np.mean(np.abs(last - profile.target_force_n) <= 1.0) > 0.97
    assert all(s in ("hold", "search") for s in states[-3000:])
    believed = pressed.op.belief["p"].position
    offset = pressed.held.tcp - believed
    tangential = offset - (offset @ NORMAL) * NORMAL
    assert np.linalg.norm(tangential) < profile.sweep_amplitude_max_m + 0.003
    assert trace.valid[-1]  # the toy's window was found and the image is held valid


def test_the_approach_is_a_smooth_reach_that_does_not_touch_the_skin(pressed):
    trace = pressed.trace
    approach = [i for i, s in enumerate(trace.state) if s == "approach"]
    assert trace.arrays("force")[approach].max() == 0.0
    ref = trace.arrays("reference")[approach]
    step = np.linalg.norm(np.diff(ref, axis=0), axis=1)
    assert step.max() < 1.875 * pressed.op.profile.reach_speed_m_s * 0.001 * 1.5


def test_retract_lifts_off_along_the_normal_and_idles(pressed):
    after, profile = pressed.after, pressed.op.profile
    assert after.state[-1] == "idle" and "retract" in after.state
    assert after.arrays("force")[-1] == 0.0
    height = -(pressed.follower.tcp_position - POINT) @ NORMAL
    assert height > profile.retract_distance_m - 0.02


def shadowed(follower):
    return SimpleNamespace(
        in_contact=follower.force_n > 0.2,
        pleura_visible_fraction=0.1,
        pleura_tilt_rad=0.0,
        valid=False,
    )


def test_on_shadowed_images_the_operator_sweeps_across_the_ribs_and_keeps_the_force():
    profile = preset("expert")
    op = operator(profile)
    follower = toy_follower()
    op.align(tuple(follower.tcp_position), tuple(follower.tcp_orientation))
    op.start_point("p")
    trace = run(op, follower, 14.0, frames=shadowed)
    assert "search" in trace.state and trace.state[-1] == "search"
    searching = [i for i, s in enumerate(trace.state) if s == "search"]
    assert len(searching) > 4000
    point = op.belief["p"]
    ref = trace.arrays("reference")[searching] - point.position
    across = ref @ point.across_ribs
    along = ref @ point.rib_direction
    assert across.max() - across.min() > 2 * profile.sweep_amplitude_min_m
    assert across.max() - across.min() < 2 * profile.sweep_amplitude_max_m + 0.004
    assert along.max() - along.min() < 0.004  # the sweep is across the ribs, not along them
    turns = np.sum(np.diff(np.sign(np.diff(across[::50]))) != 0)
    assert turns >= 4
    force = trace.arrays("force")[searching]
    assert np.abs(force.mean() - profile.target_force_n) < 1.0


def test_a_tilted_image_is_rotated_level_whatever_the_tilt_sign_convention():
    for tilt in (0.12, -0.12):
        op = operator(preset("expert"))
        follower = toy_follower(window_m=0.05, tilt_offset_rad=tilt)
        op.align(tuple(follower.tcp_position), tuple(follower.tcp_orientation))
        op.start_point("p")
        trace = run(op, follower, 14.0)
        assert "search" in trace.state
        assert trace.valid[-1], f"tilt {tilt}: still {follower.ultrasound()}"
        assert abs(follower.tilt_rad()) < 0.05


def test_with_a_delay_the_attenuated_loop_still_presses_and_holds():
    profile = preset("naive")
    op = operator(profile, seed=4)
    follower = toy_follower(delay_steps=100)  # 100 ms each way
    op.align(tuple(follower.tcp_position), tuple(follower.tcp_orientation))
    op.start_point("p")
    trace = run(op, follower, 16.0, ForceRenderer(delay_s=0.1))
    last = trace.arrays("force")[-3000:]
    assert np.abs(last.mean() - profile.target_force_n) < 0.5
    assert np.mean(np.abs(last - profile.target_force_n) <= 1.0) > 0.95


def references(seed: int, belief_seed: int = 3) -> np.ndarray:
    op = operator(preset("naive"), seed=seed, belief_seed=belief_seed)
    follower = toy_follower()
    op.align(tuple(follower.tcp_position), tuple(follower.tcp_orientation))
    op.start_point("p")
    return run(op, follower, 2.0).arrays("reference")


def test_a_run_is_reproducible_from_its_seed():
    np.testing.assert_array_equal(references(9), references(9))
    assert not np.array_equal(references(9), references(10))
    assert not np.array_equal(references(9), references(9, belief_seed=4))


def test_commands_and_unknown_points():
    op = operator(preset("expert"))
    with pytest.raises(KeyError):
        op.start_point("nowhere")
    op.align(tuple(START_TCP), START_Q)
    op.start_point("p")
    assert op.state == "idle"  # takes effect at the next read
    op.read(0)
    assert (op.state, op.current_point) == ("approach", "p")
    op.stop()
    op.read(MS)
    assert op.state == "idle"
    assert isinstance(Trace(), Trace) and math.isfinite(op.contact_force_n)


def test_without_attenuation_the_delayed_contact_loop_rings():
    """Why the renderer attenuates by default: the same loop at 100 ms each way, unattenuated,
    bounces on the skin instead of holding the force."""
    op = operator(preset("expert"), seed=4)
    follower = toy_follower(delay_steps=100)
    op.align(tuple(follower.tcp_position), tuple(follower.tcp_orientation))
    op.start_point("p")
    plain = ForceRenderer(RenderingParams(attenuate_with_delay=False), delay_s=0.1)
    force = run(op, follower, 12.0, plain).arrays("force")[-4000:]
    assert force.std() > 2.0 and force.max() > 10.0
