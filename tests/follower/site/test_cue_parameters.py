"""The haptic cue's parameters travel: set on the follower (VFParams), felt at the leader.

The follower's fixtures send the cue's activation and its parameters in VFStatus; the
leader's renderer synthesises the wave from what arrives. Here the follower's amplitude and
frequency differ from the schema's defaults, and the leader's rendered wrench (contact gain
0, so it is the cue alone) must show them.
"""

from __future__ import annotations

import threading

import numpy as np
from pleura_testing import wait_for

from schemas import VFStatus, encode
from services.follower.core.fixture_slot import FixtureSlot
from services.follower.simulation.simulated_arm import build_simulated_arm
from services.follower.site.follower_site import FollowerSite
from services.follower.site.geometry_files import GeometryFiles
from services.geometry import so3
from services.leader.force_rendering import ForceRenderer, RenderingParams
from services.leader.site import LeaderSite
from services.site.site import Site
from services.vf import VFParams

from .standing_chest import PushOntoRib, standing_model

CUE = VFParams(cue_amplitude_n=1.5, cue_frequency_hz=40.0, cue_torque_gain=0.6)


class FeelingPush(PushOntoRib):
    """PushOntoRib, its probe tilted 0.6 rad off the aligned pose (past the 0.4 rad cones,
    so the orientation cue acts too), keeping what the device was asked to render."""

    def __init__(self, target: np.ndarray) -> None:
        super().__init__(target)
        self.rendered: list[tuple[int, tuple[float, ...]]] = []

    def align(self, position, orientation) -> None:
        super().align(position, so3.compose(so3.exp((0.6, 0.0, 0.0)), orientation))

    def render(self, wrench, t_ns: int) -> None:
        self.rendered.append((t_ns, tuple(wrench)))

    def vibrating(self) -> int:
        return sum(1 for _, w in self.rendered if any(w[:3]))


def test_the_followers_cue_parameters_shape_the_leaders_rendered_wrench(
    hub_and_peer, tmp_path
) -> None:
    hub, peer = hub_and_peer
    model = standing_model()
    rib = next(t for t in model.tubes if t.side == "left" and t.rib == 3)
    centre = rib.centre_line[len(rib.centre_line) // 3].astype(float)
    slot = FixtureSlot(params=CUE, transfer=GeometryFiles(root=str(tmp_path)))
    with Site("follower", "cue", hub, stats_period_s=0) as fs:
        follower = FollowerSite(fs, build_simulated_arm(), fixtures=slot, rt_priority=20)
        runner = threading.Thread(target=follower.run, daemon=True)
        runner.start()
        try:
            with Site("leader", "cue", peer, stats_period_s=0) as ls:
                statuses = ls.subscribe(ls.keys.follower_vf, VFStatus, maxlen=100_000)
                # Before any model: no fixture steps yet, the parameters go out all the same.
                assert wait_for(lambda: statuses.queued > 0, 10.0)
                first = statuses.drain()[0].message
                assert (first.cue_amplitude_n, first.cue_frequency_hz) == (1.5, 40.0)
                slot.load_payload(encode(model)).result(timeout=120)
                assert wait_for(lambda: slot.swaps > 0, 10.0)
                device = FeelingPush(centre)
                renderer = ForceRenderer(RenderingParams(contact_gain=0.0))
                leader = LeaderSite(ls, device, renderer=renderer)
                lt = threading.Thread(target=leader.run, args=(40.0,), daemon=True)
                lt.start()
                assert wait_for(lambda: device.vibrating() > 500, 30.0)
                leader.stop()
                lt.join(10)
                received = [r.message for r in statuses.drain()]
                active = [s for s in received if s.position_active]
        finally:
            follower.stop()
            runner.join(5)
            follower.close()
    assert active, "the push never activated a position constraint"
    sent = {(s.cue_amplitude_n, s.cue_frequency_hz, s.cue_torque_gain) for s in active}
    assert sent == {(1.5, 40.0, 0.6)}  # the follower's parameters, not the schema's defaults
    times = np.array([t for t, _ in device.rendered]) * 1e-9
    forces = np.array([w[:3] for _, w in device.rendered])
    magnitude = np.linalg.norm(forces, axis=1)
    # Amplitude: the wave peaks at the follower's 1.5 N (0.45 N is the default).
    assert 1.45 <= magnitude.max() <= 1.5 + 1e-9
    # Frequency: the wave's period, from its upward zero crossings along its own (the
    # probe's) axis, between samples at most 5 ms apart (a loaded machine skips cycles):
    # the follower's 40 Hz (the default would be 80).
    on = magnitude > 1e-9
    axis = forces[on][np.argmax(magnitude[on])] / magnitude[on].max()
    along = forces @ axis
    up = (along[:-1] <= 0.0) & (along[1:] > 0.0) & on[:-1] & on[1:] & (np.diff(times) < 5e-3)
    periods = np.diff(times[1:][up])
    periods = periods[periods < 0.05]  # one period each, not across a pause
    assert len(periods) > 10
    assert 36.0 <= 1.0 / np.median(periods) <= 44.0
    # Torque: T_c = b ω_err, b the follower's 0.6 N·m/rad (the default is 0.2). While the
    # link is fresh the leader renders the newest status as it is: most rendered torques
    # are 0.6 times the error of a status the follower sent.
    errors = np.sort([np.linalg.norm(s.orientation_error) for s in received])
    torques = np.linalg.norm(np.array([w[3:] for _, w in device.rendered]), axis=1)
    torques = torques[torques > 0.0]
    assert len(torques) > 100
    at = np.searchsorted(errors, torques / 0.6)
    above, below = errors[np.minimum(at, len(errors) - 1)], errors[np.maximum(at - 1, 0)]
    matching = np.isclose(torques / 0.6, above, rtol=1e-9, atol=0.0) | np.isclose(
        torques / 0.6, below, rtol=1e-9, atol=0.0
    )
    assert matching.mean() > 0.5
