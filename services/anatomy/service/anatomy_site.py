"""The anatomy site on Zenoh: publishes each session's AnatomyModel and answers late joiners.

A model is published on `pleura/{session}/anatomy/model` whenever it changes and answered to
`.../anatomy/model/latest` queries, so a follower or GUI that starts later still gets it.
Fit requests arrive on `pleura/anatomy/fit` (see fit_service.py).
"""

from __future__ import annotations

import threading

from schemas import AnatomyModel, SessionKeys
from services.site.qos import StreamKind
from services.site.site import Site


class AnatomySite:
    def __init__(self, site: Site) -> None:
        self.site = site
        self.models: dict[str, AnatomyModel] = {}
        self._lock = threading.Lock()
        self._declared: set[str] = set()
        self._declare(site.keys.session)

    def _declare(self, session: str) -> None:
        if session in self._declared:
            return
        self._declared.add(session)
        self.site.declare_latest(SessionKeys(session).anatomy_latest, lambda: self.current(session))

    def current(self, session: str | None = None) -> AnatomyModel | None:
        with self._lock:
            return self.models.get(session or self.site.keys.session)

    @property
    def model(self) -> AnatomyModel | None:
        return self.current()

    def set_model(self, model: AnatomyModel, session: str | None = None) -> AnatomyModel:
        """Stamp the model as this site's message, publish it on the session, keep it."""
        session = session or self.site.keys.session
        self._declare(session)
        fields = {
            k: v for k, v in model.__dict__.items() if k not in ("epoch", "seq", "send_time_ns")
        }
        publisher = self.site.publisher(
            SessionKeys(session).anatomy_model, AnatomyModel, StreamKind.BULK
        )
        published = publisher.publish(**fields)
        with self._lock:
            self.models[session] = published
        if session == self.site.keys.session:
            self.site.publish_settings(model_id=published.model_id, subject_id=published.subject_id)
        return published
