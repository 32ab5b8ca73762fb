"""The follower site on Zenoh: the simulated iiwa under Cartesian impedance at 1 kHz.

Per cycle: drain the leader commands that arrived (already through the site's network model
and the decoder's validation), run `FollowerCore` (safety gate, reference filter slot,
validation again, approach limiter, impedance law, physics step), publish FollowerState with
the echo of the last accepted command, and publish every safety transition as an exam event.
The core owns no clock: the site passes its clock's time (wall or lockstep).
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import zenoh

from schemas import EStop, ExamEvent, FollowerState, LeaderCommand, VFStatus, VFSwitch
from services.follower.core.follower_core import FollowerCore, FollowerCoreConfig, identity_filter
from services.follower.simulation.simulated_arm import SimulatedArm
from services.site.qos import StreamKind
from services.site.rate_loop import FixedRateLoop
from services.site.site import Received, Site
from services.vf.cues import CueParameters

log = logging.getLogger("pleura.follower")


class FollowerSite:
    """Runs `FollowerCore` on the site's clock and speaks Zenoh for it."""

    def __init__(
        self,
        site: Site,
        arm: SimulatedArm,
        config: FollowerCoreConfig | None = None,
        fixtures: Any = None,
        rate_hz: float = 1000.0,
        rt_priority: int | None = None,
        estopped: bool = False,
    ) -> None:
        self.site = site
        self.arm = arm
        skin = arm.scene.skin
        self.fixtures = fixtures
        """A FixtureSlot (the virtual fixtures), or None: the reference passes through."""
        self.core = FollowerCore(
            arm.robot,
            arm.model,
            config,
            reference_filter=fixtures if fixtures is not None else identity_filter,
            skin_distance=skin.distance,
            skin_normal=skin.normal_below,
            follower_epoch=site.epoch,
        )
        self.loop = FixedRateLoop(round(1e9 / rate_hz), site.clock, realtime_priority=rt_priority)
        self.estopped = estopped
        self._lockstep = site.clock.name == "lockstep"
        self._commands = site.subscribe(
            site.keys.leader_cmd, LeaderCommand, maxlen=256, deferred=True
        )
        site.subscribe(site.keys.estop, EStop, self._on_estop)
        self._state = site.publisher(site.keys.follower_state, FollowerState, StreamKind.CONTROL)
        self._vf = site.publisher(site.keys.follower_vf, VFStatus, StreamKind.CONTROL)
        self._events = site.publisher(site.keys.exam_events, ExamEvent, StreamKind.EVENT)
        if fixtures is not None:
            site.subscribe(site.keys.vf_switch, VFSwitch, self._on_vf_switch)
            # Raw bytes: the worker process decodes and validates the model, not this one.
            site.session.declare_subscriber(site.keys.anatomy_model, self._on_model_sample)
            # An anatomy site that (re)appears may hold a model published before we met it.
            site.session.liveliness().declare_subscriber(
                site.keys.alive("anatomy"), self._on_anatomy_alive
            )
            fixtures.start_worker()
        self._cue_fields = (
            CueParameters.of(fixtures.params).status_fields() if fixtures is not None else {}
        )
        """The cue's parameters for VFStatus before the fixtures' first step (after it, the
        step's result carries them)."""
        self.last_result: Any = None
        self.failures = 0
        self.max_force_n = 0.0
        site.extra_statistics = self.loop.link_statistics_fields

    def pending_commands(self) -> list[Received[LeaderCommand]]:
        """The leader's commands received and decoded, not yet taken by a cycle (what the
        next cycle drains, oldest first); on the wall clock they are decoded by that cycle,
        so this is empty between cycles there."""
        return self._commands.peek()

    def _on_estop(self, received: Received[EStop]) -> None:
        message = received.message
        if message.engaged != self.estopped:
            log.warning(
                "e-stop %s by %s: %s",
                "engaged" if message.engaged else "released",
                message.source or "?",
                message.reason,
            )
        self.estopped = bool(message.engaged)

    def _on_vf_switch(self, received: Received[VFSwitch]) -> None:
        enabled = bool(received.message.enabled)
        if enabled != self.fixtures.enabled:
            self.fixtures.enabled = enabled
            self._event("vf.on" if enabled else "vf.off", detail=received.message.source)

    def _on_model_sample(self, sample: Any) -> None:
        if self.fixtures.load_payload(sample.payload.to_bytes()) is not None:
            log.info("new anatomy model: building its fixtures")

    def _on_anatomy_alive(self, sample: Any) -> None:
        if sample.kind == zenoh.SampleKind.PUT:  # never query inside a callback: a thread
            threading.Thread(target=self.fetch_model_soon, name="fetch-model", daemon=True).start()

    def fetch_model_soon(self, attempts: int = 4) -> bool:
        """Ask for the model a little after the anatomy site appeared, and again while its
        queryable is not reachable yet."""
        for attempt in range(attempts):
            time.sleep(0.3 if attempt == 0 else 1.0)
            if self.fetch_model():
                return True
        return False

    def fetch_model(self, timeout_s: float = 3.0) -> bool:
        """Late joiner: ask the anatomy site for the session's current model."""
        if self.fixtures is None:
            return False
        for reply in self.site.session.get(self.site.keys.anatomy_latest, timeout=timeout_s):
            if reply.ok is not None:
                self.fixtures.load_payload(reply.ok.payload.to_bytes())
                return True
        return False

    def cycle(self, k: int, deadline_ns: int) -> None:
        now = self.site.clock.now_ns()
        if self._lockstep:
            # Everything drained here arrived during the previous simulated period.
            commands = [(r.message, now) for r in self._commands.drain()]
        else:
            commands = [(r.message, r.recv_ns) for r in self._commands.drain()]
        try:
            result = self.core.cycle(now, commands, estop=self.estopped)
        except Exception:
            # A bug in the cycle must not end the loop; stop motion and say so.
            self._fail("control cycle", estop=True)
            return
        self.last_result = result
        try:
            self._publish(result, now, deadline_ns)
        except Exception:
            self._fail("publishing", estop=False)

    def _publish(self, result: Any, now: int, deadline_ns: int) -> None:
        fx, fy, fz = result.wrench[0], result.wrench[1], result.wrench[2]
        force = float(max(abs(fx), abs(fy), abs(fz)))  # plain floats: no numpy call per cycle
        if force > self.max_force_n:
            self.max_force_n = force
        for transition in result.transitions:
            self._event(transition.event_kind, detail=transition.reason)
        sim_time = deadline_ns if self._lockstep else None
        state = self._state.fields()
        state.update(self.core.gate.echo(now))
        state.update(result.follower_state_fields())
        state["sim_time_ns"] = sim_time
        self._state.send_fields(state)
        fixtures = self.fixtures
        status = self._vf.fields()
        if fixtures is not None and fixtures.last is not None:
            status.update(fixtures.last.status_fields())
        else:
            status.update(self._cue_fields)
            status["enabled"] = bool(fixtures is not None and fixtures.enabled)
        status["sim_time_ns"] = sim_time
        self._vf.send_fields(status)

    def _fail(self, what: str, estop: bool) -> None:
        self.failures += 1
        if self.failures <= 3 or self.failures % 1000 == 0:
            log.exception("follower %s failed (#%d)%s", what, self.failures,
                          "; e-stopped" if estop else "")  # fmt: skip
        if estop and not self.estopped:
            self.estopped = True
            try:
                self._event("safety.fault", detail=f"{what} raised")
            except Exception:
                log.exception("could not publish the fault event")

    def _event(self, kind: str, detail: str) -> None:
        """Publish an exam event (a safety transition, VF on/off) of this site."""
        self._events.publish(
            site=self.site.name, kind=kind, detail=detail, point=None, values={},
            sim_time_ns=self.site.sim_time_ns(),
        )  # fmt: skip

    def run(self, duration_s: float | None = None) -> None:
        cycles = None if duration_s is None else int(duration_s * 1e9 / self.loop.period_ns)
        self.loop.run(self.cycle, max_cycles=cycles)

    def stop(self) -> None:
        """Safe from a signal handler: only asks the loop to end."""
        self.loop.stop()
        self.site.clock.stop()

    def close(self) -> None:
        """After the loop has ended: the fixtures' worker process goes too."""
        if self.fixtures is not None:
            self.fixtures.close()
