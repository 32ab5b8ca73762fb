"""The browser device: the gizmo drives the reference relative to where the probe was when
the clutch engaged (no jump), releases with the clutch or when the GUI goes quiet."""

from __future__ import annotations

import math

import numpy as np

import schemas as s
from services.geometry import so3
from services.leader.browser_device import BrowserDevice
from services.site.sequence_tracker import SeqVerdict
from services.site.site import Received

TCP_P = (0.85, 0.0, 0.40)
TCP_Q = (0.7071068, 0.0, 0.7071068, 0.0)


class FakeInputs:
    def __init__(self) -> None:
        self.received: Received | None = None
        self.now = 0

    def put(self, position, orientation, clutch: bool) -> None:
        message = s.GuiInput(
            epoch=1, seq=1, send_time_ns=1, position=position, orientation=orientation,
            clutch=clutch,
        )  # fmt: skip
        self.received = Received(message, "k", self.now, SeqVerdict.IN_ORDER)

    def latest(self):
        return self.received


def _device() -> tuple[BrowserDevice, FakeInputs]:
    inputs = FakeInputs()
    device = BrowserDevice(inputs, clock_ns=lambda: inputs.now)
    device.align(TCP_P, TCP_Q)
    return device, inputs


def test_without_input_or_clutch_it_holds_the_probe_disengaged() -> None:
    device, inputs = _device()
    reading = device.read(0)
    assert not reading.engaged and reading.position == TCP_P
    inputs.put((0.0, 0.3, 0.1), (1.0, 0, 0, 0), clutch=False)
    reading = device.read(0)
    assert not reading.engaged and reading.position == TCP_P


def test_engaging_does_not_jump_and_motion_is_relative() -> None:
    device, inputs = _device()
    gizmo_p, gizmo_q = (0.5, 0.2, 0.9), (1.0, 0.0, 0.0, 0.0)  # anywhere: no jump
    inputs.put(gizmo_p, gizmo_q, clutch=True)
    first = device.read(0)
    assert first.engaged and np.allclose(first.position, TCP_P)
    assert np.allclose(first.orientation, TCP_Q, atol=1e-6)
    turn = so3.exp((0.0, 0.0, 0.1))
    inputs.put((0.51, 0.2, 0.88), so3.compose(turn, gizmo_q), clutch=True)
    moved = device.read(1)
    assert np.allclose(moved.position, (0.86, 0.0, 0.38))
    expected = so3.compose(turn, TCP_Q)
    assert abs(sum(a * b for a, b in zip(moved.orientation, expected, strict=True))) > 1 - 1e-9
    assert device.engagements == 1


def test_release_holds_and_re_engaging_re_anchors_on_the_tcp() -> None:
    device, inputs = _device()
    inputs.put((0.0, 0.0, 0.0), (1.0, 0, 0, 0), clutch=True)
    device.read(0)
    inputs.put((0.02, 0.0, 0.0), (1.0, 0, 0, 0), clutch=True)
    assert np.allclose(device.read(0).position, (0.87, 0.0, 0.40))
    inputs.put((0.02, 0.0, 0.0), (1.0, 0, 0, 0), clutch=False)
    released = device.read(0)
    assert not released.engaged and np.allclose(released.position, (0.87, 0.0, 0.40))
    device.observe_state((0.86, 0.0, 0.41), TCP_Q, (0.0,) * 6)  # the probe settled here
    inputs.put((0.3, 0.3, 0.3), (1.0, 0, 0, 0), clutch=True)
    again = device.read(0)
    assert again.engaged and np.allclose(again.position, (0.86, 0.0, 0.41))
    assert device.engagements == 2


def test_a_quiet_gui_releases_the_clutch() -> None:
    device, inputs = _device()
    inputs.put((0.0, 0.0, 0.0), (1.0, 0, 0, 0), clutch=True)
    assert device.read(0).engaged
    inputs.now = int(1.1e9)  # no new input for 1.1 s
    assert not device.read(0).engaged
    assert math.isfinite(device.read(0).position[0])


def test_a_person_runs_the_exam_protocol_with_the_browser_device(hub_and_peer) -> None:
    """`pleura leader --device browser --exam`: the protocol runs without a virtual
    operator; the GUI learns the current point from the exam events it publishes."""
    import argparse

    from pleura_testing import wait_for

    from services.cli.leader import device_and_exam, register
    from services.site.site import Site

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(
        ["leader", "--session", "bx", "--device", "browser", "--exam", "--points", "R2,L4"]
    )
    hub, peer = hub_and_peer
    with Site("gui", "bx", hub, stats_period_s=0) as gui, Site(
        "leader", "bx", peer, stats_period_s=0
    ) as site:
        events = gui.subscribe(gui.keys.exam_events, s.ExamEvent)
        device, exam = device_and_exam(args, site)
        assert isinstance(device, BrowserDevice)
        assert exam is not None and exam.operator is None
        assert exam.protocol.plan.points == ("right_ics2_mcl", "left_ics4_mcl")
        assert wait_for(lambda: len(gui.session.info.peers_zid()) > 0)
        exam.start(0)
        got: list = []

        def point_started() -> bool:
            got.extend(r.message for r in events.drain())
            return any(e.kind == "exam.point_started" for e in got)

        assert wait_for(point_started, 5.0)
        started = [e for e in got if e.kind == "exam.point_started"]
        assert [e.point for e in started] == ["right_ics2_mcl"]
