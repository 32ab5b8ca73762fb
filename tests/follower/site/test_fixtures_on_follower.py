"""The virtual fixtures in the live follower: a model loads without a glitch, a probe pushed
onto a rib is held off it, and VF off is the paper's pass-through baseline."""

from __future__ import annotations

import threading
import time

import numpy as np
from pleura_testing import observe_for, wait_for

from schemas import ExamEvent, FollowerState, VFStatus, VFSwitch, encode
from services.follower.core.fixture_slot import FixtureSlot
from services.follower.simulation.simulated_arm import build_simulated_arm
from services.follower.site.follower_site import FollowerSite
from services.follower.site.geometry_files import GeometryFiles
from services.leader.site import LeaderSite
from services.site.site import Site

from .standing_chest import PushOntoRib, standing_model


def test_fixtures_hold_the_probe_off_a_rib_and_switch_off(hub_and_peer) -> None:
    hub, peer = hub_and_peer
    model = standing_model()
    rib = next(t for t in model.tubes if t.side == "left" and t.rib == 3)
    centre = rib.centre_line[len(rib.centre_line) // 3].astype(float)
    payload = encode(model)  # as it comes off the wire
    arm = build_simulated_arm()
    slot = FixtureSlot(transfer=GeometryFiles())
    with Site("follower", "vfz", hub, stats_period_s=0) as fs:
        follower = FollowerSite(fs, arm, fixtures=slot, rt_priority=20)
        runner = threading.Thread(target=follower.run, daemon=True)
        runner.start()
        try:
            assert wait_for(lambda: follower.loop.cycles > 500, 10.0)  # past start-up

            def missed() -> int:
                return follower.loop.misses + follower.loop.skipped

            def misses_while_loading(model_payload: bytes) -> tuple[int, int]:
                """Misses in a quiet 3 s window, then in a window with a build and swap."""
                before = missed()
                observe_for(3.0)
                quiet = missed() - before
                swaps = slot.swaps
                before = missed()
                started = time.monotonic()
                slot.load_payload(model_payload).result(timeout=120)
                assert wait_for(lambda: slot.swaps > swaps, 10.0)
                observe_for(max(0.0, 3.0 - (time.monotonic() - started)))  # the same length
                return quiet, missed() - before

            # Built in another process, memory-mapped, swapped between two cycles: the
            # swap window misses about as many cycles as a quiet one. (Building it in a
            # thread of this process misses about 2000.) On this virtual machine a quiet 3 s
            # window alone misses 0–30 cycles (its hypervisor takes a vCPU away for
            # milliseconds), so the slack is 40 cycles, still fifty times below a build that
            # stalls the loop, and a second model is swapped in when the first window was
            # not clean: a swap that stalls the loop fails both.
            slack = 40
            baseline, during = misses_while_loading(payload)
            if during > baseline + slack:
                again = model.model_copy(update={"model_id": "standing-synthetic-again"})
                baseline, during = misses_while_loading(encode(again))
            assert during <= baseline + slack
            with Site("leader", "vfz", peer, stats_period_s=0) as ls:
                vf = ls.subscribe(ls.keys.follower_vf, VFStatus, maxlen=100_000)
                fstate = ls.subscribe(ls.keys.follower_state, FollowerState, maxlen=100_000)
                events = ls.subscribe(ls.keys.exam_events, ExamEvent)
                push = PushOntoRib(centre)
                leader = LeaderSite(ls, push)
                lt = threading.Thread(target=leader.run, daemon=True)
                lt.start()
                try:  # the leader pushes until the checks are done
                    states: list[VFStatus] = []

                    def pushed() -> bool:  # the push done, and the reference past the rib
                        states.extend(r.message for r in vf.drain())
                        reference = follower.last_result.reference_position
                        return push.elapsed_s >= push.DURATION_S and reference[0] > centre[0] + 0.01

                    assert wait_for(pushed, 10.0)
                    assert any(s.position_active and rib.rib_id in s.active_ribs for s in states)
                    result = follower.last_result
                    assert result.reference_position[0] > centre[0] + 0.01  # pushed past the rib
                    # The constrained probe (2 mm sphere) never entered a tube: it stays farther
                    # from every centre line than the tube's semi-minor axis (its thinnest
                    # half-width) plus the radius, less the tessellation's chord error.
                    path = np.array([r.message.constrained_position for r in fstate.drain()])
                    assert len(path) > 1000
                    for tube in model.tubes:
                        line = tube.centre_line.astype(float)
                        apart = np.linalg.norm(path[:, None, :] - line[None, :, :], axis=2)
                        gaps = apart.min(axis=1)
                        assert gaps.min() > tube.minor_axis_m / 2 + 0.002 - 0.0005, tube.rib_id
                    switch = ls.publisher(ls.keys.vf_switch, VFSwitch)
                    assert wait_for(lambda: switch.matched)
                    switch.publish(enabled=False, source="test")
                    assert wait_for(lambda: not slot.enabled, 2.0)
                    # Off: the fixtures pass their input (the rate-limited reference) through,
                    # and the controller's input, validated one bounded step a cycle, reaches
                    # it from where the fixtures held the probe.
                    def passed_through() -> bool:
                        off = slot.last
                        return (
                            off is not None
                            and not off.enabled
                            and np.allclose(
                                follower.last_result.constrained_position, off.position, atol=1e-3
                            )
                        )

                    assert wait_for(passed_through, 2.0)
                    off = slot.last
                    assert off is not None and not off.enabled
                    assert np.allclose(off.position_error, 0.0, atol=1e-9)
                    # (read from another thread than the loop's: within a cycle's step)
                    assert np.allclose(
                        follower.last_result.constrained_position, off.position, atol=1e-3
                    )
                    assert wait_for(
                        lambda: any(r.message.kind == "vf.off" for r in events.drain()), 2.0
                    )
                finally:
                    leader.stop()
                    lt.join(10)
        finally:
            follower.stop()
            runner.join(5)
            follower.close()
