"""The demo's one live line: which point, for how long, what the image shows, the last event.

It listens to the exam's events, its result and the ultrasound frames on its own session.
"""

from __future__ import annotations

import threading
import time


class ProgressLine:
    """Listens to the exam's events, result and ultrasound frames for the live line."""

    def __init__(self, hub: str, session: str, n_points: int) -> None:
        from schemas import SessionKeys

        self.hub = hub
        self.keys = SessionKeys(session)
        self.n_points = n_points
        self.result: dict | None = None
        self._point = "-"
        self._index = 0
        self._point_t0 = time.monotonic()
        self._last_event = "waiting for the leader"
        self._contact = False
        self._visible = 0.0
        self._valid = False
        self._lock = threading.Lock()

    def __enter__(self) -> ProgressLine:
        from services.site.zenoh_config import TransportOptions, open_session

        options = TransportOptions(connect=[self.hub], listen=["tcp/127.0.0.1:0"])
        self._session = open_session(options)
        zs = self._session.__enter__()
        self._subs = [
            zs.declare_subscriber(self.keys.exam_events, self._on_event),
            zs.declare_subscriber(self.keys.exam_result, self._on_result),
            zs.declare_subscriber(self.keys.follower_us, self._on_us),
        ]
        return self

    def __exit__(self, *exc) -> None:
        for sub in self._subs:
            sub.undeclare()
        self._session.__exit__(*exc)

    def _on_event(self, sample) -> None:
        from schemas import ExamEvent, PayloadError, decode

        try:
            event = decode(sample.payload.to_bytes(), ExamEvent)
        except PayloadError:
            return
        with self._lock:
            if event.kind == "exam.point_started":
                self._point = event.point or "-"
                self._index = int(event.values.get("index", 0)) + 1
                self._point_t0 = time.monotonic()
            if event.kind.startswith(("exam.", "safety.")):
                self._last_event = event.kind + (f" {event.point}" if event.point else "")

    def _on_result(self, sample) -> None:
        import ormsgpack

        fields = ormsgpack.unpackb(sample.payload.to_bytes())
        self.result = {k: v for k, v in fields.items() if not k.startswith("_")}

    def _on_us(self, sample) -> None:
        import ormsgpack

        fields = ormsgpack.unpackb(sample.payload.to_bytes())
        self._contact = bool(fields.get("in_contact"))
        self._visible = float(fields.get("pleura_visible_fraction", 0.0))
        self._valid = bool(fields.get("valid"))

    def line(self) -> str:
        with self._lock:
            elapsed = time.monotonic() - self._point_t0 if self._index else 0.0
            image = (
                f"pleura {100 * self._visible:3.0f} % visible{' VALID' if self._valid else ''}"
                if self._contact
                else "no contact"
            )
            return (
                f"point {self._index}/{self.n_points} {self._point:<15} {elapsed:5.1f} s | "
                f"{image:<26} | {self._last_event:<34}"
            )
