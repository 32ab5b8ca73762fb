"""The GUI's Zenoh edge: the newest sample of every stream it shows, polled at display rate.

The 1 kHz streams (state, VF) and the image streams are read from Zenoh's one-sample ring
(`subscribe_latest`): nothing runs in this process per 1 kHz sample. Events, link statistics
and the model are few and queued. The gizmo's pose and clutch go out as GuiInput.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

from schemas import (
    AnatomyModel,
    CameraFrame,
    ExamEvent,
    FollowerState,
    GuiInput,
    LinkStatistics,
    UltrasoundFrame,
    VFStatus,
)
from services.site.qos import StreamKind
from services.site.site import Site

CAMERAS = 2


@dataclass
class Snapshot:
    """What the GUI draws this frame (None: nothing received yet)."""

    state: FollowerState | None = None
    vf: VFStatus | None = None
    ultrasound: UltrasoundFrame | None = None
    cameras: dict[int, CameraFrame] = field(default_factory=dict)
    leader_stats: LinkStatistics | None = None
    follower_stats: LinkStatistics | None = None
    events: list[ExamEvent] = field(default_factory=list)
    model: AnatomyModel | None = None
    """Set only on the frame a new model arrived."""


class GuiFeed:
    def __init__(self, site: Site) -> None:
        self.site = site
        keys = site.keys
        self._state = site.subscribe_latest(keys.follower_state, FollowerState)
        self._vf = site.subscribe_latest(keys.follower_vf, VFStatus)
        self._us = site.subscribe_latest(keys.follower_us, UltrasoundFrame)
        self._cameras = [
            site.subscribe_latest(keys.follower_camera(i), CameraFrame) for i in range(CAMERAS)
        ]
        self._events = site.subscribe(keys.exam_events, ExamEvent, maxlen=256)
        self._leader_stats = site.subscribe(keys.net_stats("leader"), LinkStatistics, maxlen=4)
        self._follower_stats = site.subscribe(keys.net_stats("follower"), LinkStatistics, maxlen=4)
        self._models = site.subscribe(keys.anatomy_model, AnatomyModel, maxlen=2)
        self._input = site.publisher(keys.leader_gui_input, GuiInput, StreamKind.CONTROL)
        self._asked: AnatomyModel | None = None
        self._model_id = ""
        self._stop = threading.Event()
        self._asker = threading.Thread(target=self._ask_model, name="gui-model", daemon=True)
        self._asker.start()

    def _ask_model(self) -> None:
        """A late joiner asks the anatomy site for the current model until it has one."""
        while not self._stop.is_set() and not self._model_id:
            model = self.site.query_latest(self.site.keys.anatomy_latest, AnatomyModel, 2.0)
            if model is not None:
                self._asked = model
                return
            self._stop.wait(1.0)

    def poll(self) -> Snapshot:
        snap = Snapshot()
        for name, sub in (("state", self._state), ("vf", self._vf), ("ultrasound", self._us)):
            received = sub.latest()
            setattr(snap, name, None if received is None else received.message)
        for i, sub in enumerate(self._cameras):
            received = sub.latest()
            if received is not None:
                snap.cameras[i] = received.message
        snap.events = [r.message for r in self._events.drain()]
        for name, sub in (
            ("leader_stats", self._leader_stats),
            ("follower_stats", self._follower_stats),
        ):
            got = sub.drain()
            if got:
                setattr(snap, name, got[-1].message)
        models = [r.message for r in self._models.drain()]
        if self._asked is not None:
            models.insert(0, self._asked)
            self._asked = None
        if models and models[-1].model_id != self._model_id:
            snap.model = models[-1]
            self._model_id = snap.model.model_id
        return snap

    def send_input(self, position, wxyz, clutch: bool) -> None:
        self._input.publish(
            position=tuple(float(v) for v in position),
            orientation=tuple(float(v) for v in wxyz),
            clutch=bool(clutch),
        )

    def close(self) -> None:
        self._stop.set()
        self._asker.join(timeout=3.0)
        for sub in (self._state, self._vf, self._us, *self._cameras):
            sub.undeclare()
