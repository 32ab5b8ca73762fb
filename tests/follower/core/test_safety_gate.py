"""Each safety rule triggers on the input that should trigger it (pure logic, no physics)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.follower.core.reference_validation import (
    ReferenceLimits,
    ReferenceValidator,
    validate_reference,
)
from services.follower.core.safety_gate import SafetyConfig, SafetyGate
from services.follower.core.workspace import WorkspaceBox
from services.geometry.so3 import z_axis

from ..loops import ScriptedLeader as Leader

MS = 1_000_000
Q = (1.0, 0.0, 0.0, 0.0)
START = (0.85, 0.0, 0.40)
T0 = 5_000 * MS


def run(gate, leader, start_ns, cycles, tcp=START, **command_kwargs):
    """`cycles` ms of streaming; returns (now_ns, outputs)."""
    outputs = []
    for k in range(cycles):
        now = start_ns + k * MS
        outputs.append(gate.step(now, tcp, Q, command=leader.command(now, **command_kwargs)))
    return start_ns + cycles * MS, outputs


def idle(gate, start_ns, cycles, tcp=START, estop=False):
    outputs = [gate.step(start_ns + k * MS, tcp, Q, estop=estop) for k in range(cycles)]
    return start_ns + cycles * MS, outputs


def kinds(outputs):
    return [t.mode for o in outputs for t in o.transitions]


def engaged_gate(**config):
    gate = SafetyGate(START, Q, SafetyConfig(**config))
    leader = Leader()
    now, _ = run(gate, leader, T0, 40)
    assert gate.mode == "engaged"
    return gate, leader, now


def test_engages_only_at_good_or_better():
    gate, leader = SafetyGate(START, Q), Leader()
    now, outs = run(gate, leader, T0, 10)  # too few samples: fair
    assert gate.mode == "idle" and outs[-1].link_quality == "fair"
    now, outs = run(gate, leader, now, 15)
    assert gate.mode == "engaged"
    assert outs[[bool(o.transitions) for o in outs].index(True)].link_quality in (
        "good", "excellent")
    assert kinds(outs) == ["engaged"]


def test_a_lossy_link_does_not_engage():
    gate, leader = SafetyGate(START, Q), Leader()
    now = T0
    for k in range(300):
        leader.seq += 1 if k % 10 else 3  # ~20 % of the sequence numbers never arrive
        gate.step(now, START, Q, command=leader.command(now))
        now += MS
    assert gate.mode == "idle"


def test_disengaged_command_keeps_idle_and_clutch_release_goes_idle():
    gate, leader = SafetyGate(START, Q), Leader()
    run(gate, leader, T0, 50, engaged=False)
    assert gate.mode == "idle"
    gate, leader, now = engaged_gate()
    _, outs = run(gate, leader, now, 3, engaged=False)
    assert gate.mode == "idle" and outs[0].transitions[0].reason == "disengaged"


def test_stale_commands_hold_the_last_safe_reference_then_resume():
    gate, leader, now = engaged_gate()
    target = (0.86, 0.0, 0.40)
    now, _ = run(gate, leader, now, 30, position=target)
    held = gate.position
    now, outs = idle(gate, now, 25, tcp=(0.9, 0.1, 0.5))  # 25 ms without commands
    assert gate.mode == "hold"
    assert outs[19].transitions == [] and outs[20].transitions[0].reason == "stale"
    assert all(o.position == held for o in outs)  # the TCP pose does not drag it
    # the 25 ms gap grades the link fair while it is in the 0.2 s window: hold until then
    now, outs = run(gate, leader, now, 250, position=target)
    resumed = [i for i, o in enumerate(outs) if o.transitions]
    assert gate.mode == "engaged" and len(resumed) == 1
    assert outs[resumed[0]].transitions[0].reason == "resumed"
    assert 150 <= resumed[0] <= 205


def test_long_outage_retracts_along_minus_tool_z_and_stays():
    config = SafetyConfig(outage_timeout_s=0.1)
    gate, leader, now = engaged_gate(outage_timeout_s=0.1)
    tool = (math.cos(0.3), 0.0, math.sin(0.3), 0.0)  # tool z tilted in x–z
    now, _ = run(gate, leader, now, 100, orientation=tool)
    before = np.array(gate.position)
    now, outs = idle(gate, now, 1000)  # killed leader
    assert [t.mode for o in outs for t in o.transitions] == ["hold", "retract"]
    retreat = np.array(gate.position) - before
    z_tool = np.array(z_axis(gate.orientation))
    np.testing.assert_allclose(retreat, -config.retract_distance_m * z_tool, atol=1e-9)
    steps = np.diff([o.position for o in outs], axis=0)
    assert np.linalg.norm(steps, axis=1).max() <= config.retract_speed_m_s * 1e-3 + 1e-12


def test_out_of_order_and_repeated_sequence_numbers_are_dropped():
    gate, leader, now = engaged_gate()
    leader.seq = 100
    gate.receive(leader.command(now, position=(0.86, 0, 0.4)), now)
    leader.seq = 100
    assert gate.receive(leader.command(now, position=(0.87, 0, 0.4)), now) == "repeated"
    leader.seq = 90
    assert gate.receive(leader.command(now, position=(0.87, 0, 0.4)), now) == "out_of_order"
    assert gate.rejections == {"repeated": 1, "out_of_order": 1}
    out = gate.step(now, START, Q)
    assert out.dropped == ["repeated", "out_of_order"]
    assert gate.latest.position == (0.86, 0.0, 0.4)


def test_a_new_epoch_re_engages_through_the_same_checks():
    gate, _, now = engaged_gate()
    restarted = Leader(epoch=12)
    restarted.seq = 0  # a lower seq than before: not out of order, a new stream
    now, outs = run(gate, restarted, now, 40)
    reasons = [t.reason for o in outs for t in o.transitions]
    assert reasons[:2] == ["new_epoch", "resumed"]
    assert outs[0].transitions[0].mode == "hold"
    resumed_at = next(i for i, o in enumerate(outs) if any(t.reason == "resumed"
                                                          for t in o.transitions))
    assert resumed_at >= 19  # the new stream earns its grade first
    assert gate.mode == "engaged"


def test_non_finite_and_bad_quaternions_are_rejected_with_a_reason():
    gate, leader, now = engaged_gate()
    bad = [
        ((math.nan, 0.0, 0.4), Q, "non_finite"),
        ((0.85, math.inf, 0.4), Q, "non_finite"),
        (START, (math.nan, 0.0, 0.0, 0.0), "non_finite"),
        (START, (1.2, 0.0, 0.0, 0.0), "quaternion_norm"),
        (START, (0.0, 0.0, 0.0, 0.0), "quaternion_norm"),
    ]
    for position, orientation, reason in bad:
        command = leader.command(now, position=position, orientation=orientation,
                                 construct=True)
        assert gate.receive(command, now) == reason
    assert gate.rejections == {"non_finite": 3, "quaternion_norm": 2}
    assert gate.receive(leader.command(now, orientation=(1.02, 0, 0, 0)), now) is None
    assert gate.latest.orientation == (1.0, 0.0, 0.0, 0.0)  # normalised


def test_rejected_commands_are_not_fresh():
    """A stream of garbage is an outage, not a live leader."""
    gate, leader, now = engaged_gate()
    for k in range(30):
        gate.step(now + k * MS, START, Q,
                  command=leader.command(now, position=(math.nan, 0, 0), construct=True))
    assert gate.mode == "hold"


def test_workspace_box_clamps():
    box = WorkspaceBox(lower=(0.5, -0.2, 0.2), upper=(0.9, 0.01, 0.6))
    gate, leader, now = engaged_gate(reference=ReferenceLimits(workspace=box))
    now, _ = run(gate, leader, now, 200, position=(0.88, 0.03, 0.4))
    assert gate.position == pytest.approx((0.88, 0.01, 0.4))
    assert gate.clamped > 0


def test_step_limit_approaches_and_hard_bound_rejects():
    limits = ReferenceLimits()
    gate, leader, now = engaged_gate()
    target = (0.86, 0.0, 0.40)  # 10 mm: more than one step, less than the hard bound
    now, outs = run(gate, leader, now, 30, position=target)
    steps = np.linalg.norm(np.diff([START] + [o.position for o in outs], axis=0), axis=1)
    assert steps.max() == pytest.approx(limits.max_step_m)
    assert outs[-1].position == pytest.approx(target)
    assert gate.receive(leader.command(now, position=(0.92, 0.0, 0.4)), now) == "jump"
    far = (math.cos(0.5), math.sin(0.5), 0.0, 0.0)  # 1 rad: beyond the 0.8 rad bound
    assert gate.receive(leader.command(now, orientation=far), now) == "jump"


def test_estop_freezes_at_the_measured_pose_and_releases_to_idle():
    gate, leader, now = engaged_gate()
    tcp = (0.851, 0.002, 0.399)
    out = gate.step(now, tcp, Q, estop=True, command=leader.command(now, (0.86, 0, 0.4)))
    assert gate.mode == "estop" and out.position == tcp
    assert out.transitions[0].event_kind == "safety.estop"
    outs = [gate.step(now + k * MS, START, Q, estop=True,
                      command=leader.command(now + k * MS, (0.86, 0, 0.4)))
            for k in range(1, 20)]
    assert all(o.position == tcp and o.mode == "estop" for o in outs)
    out = gate.step(now + 20 * MS, START, Q, estop=False,
                    command=leader.command(now + 20 * MS, (0.86, 0, 0.4)))
    assert out.transitions[0].mode == "idle" and out.transitions[0].reason == "estop_released"
    out = gate.step(now + 21 * MS, START, Q, command=leader.command(now + 21 * MS))
    assert gate.mode == "engaged"


def test_fault_holds_until_cleared():
    gate, leader, now = engaged_gate()
    gate.fault(now, "controller_input_non_finite")
    held = gate.position
    now, outs = run(gate, leader, now, 10, position=(0.86, 0, 0.4))
    assert all(o.mode == "fault" and o.position == held for o in outs)
    assert gate.clear_fault(now).mode == "idle"


def test_echo_repeats_the_last_accepted_command():
    gate, leader, now = engaged_gate()
    cmd = leader.command(now)
    gate.receive(cmd, now)
    echo = gate.echo(now + 3 * MS)
    assert echo == {"echo_epoch": cmd.epoch, "echo_seq": cmd.seq,
                    "echo_send_time_ns": cmd.send_time_ns, "echo_age_ns": 3 * MS}


def test_validate_reference_is_pure_and_ordered():
    limits = ReferenceLimits(workspace=WorkspaceBox((0, -1, 0), (1, 1, 1)))
    ok = validate_reference((0.5, 0, 0.5), Q, (0.5, 0, 0.5), Q, limits)
    assert ok.ok and not ok.rate_limited
    clamped = validate_reference((1.0004, 0, 0.5), Q, (0.9999, 0, 0.5), Q, limits)
    assert clamped.ok and clamped.clamped and clamped.position[0] == 1.0
    limited = validate_reference((0.51, 0, 0.5), Q, (0.5, 0, 0.5), Q, limits)
    assert limited.rate_limited and limited.position[0] == pytest.approx(0.5005)
    rot = validate_reference((0.5, 0, 0.5), (math.cos(0.05), 0, 0, math.sin(0.05)),
                             (0.5, 0, 0.5), Q, limits)
    assert rot.rate_limited
    assert validate_reference((0.5, 0, 0.5, 1), Q, (0.5, 0, 0.5), Q, limits).reason == \
        "malformed"
    rejected = validate_reference((0.6, 0, 0.5), Q, (0.5, 0, 0.5), Q, limits)
    assert not rejected.ok and rejected.reason == "jump"
    assert rejected.position == (0.5, 0.0, 0.5)


def test_reference_validator_counts_and_keeps_the_last_safe_reference():
    validator = ReferenceValidator((0.5, 0, 0.5), Q)
    validator((math.nan, 0, 0.5), Q)
    validator((0.5, 0, 0.5), (2.0, 0, 0, 0))
    check = validator((0.5002, 0, 0.5), Q)
    assert validator.rejections == {"non_finite": 1, "quaternion_norm": 1}
    assert check.ok and validator.position == (0.5002, 0.0, 0.5)


def test_rtt_comes_only_from_echoes_of_our_own_epoch():
    gate = SafetyGate(START, Q, follower_epoch=77)
    leader = Leader()
    now = T0
    for k in range(300):
        command = leader.command(now)
        command.echo_epoch = 76 if k < 150 else 77  # first an old follower's states
        gate.receive(command, now)
        now += MS
    stats = gate.monitor.statistics(now - MS)
    assert stats.rtt_s == pytest.approx(0.002)
    assert gate.monitor.rtt_samples == 150
