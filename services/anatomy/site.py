"""The anatomy site on Zenoh: publishes the session's AnatomyModel and answers late joiners.

The model is published on `pleura/{session}/anatomy/model` whenever it changes and answered
to `.../anatomy/model/latest` queries, so a follower or GUI that starts later still gets it.
"""

from __future__ import annotations

import threading

from schemas import AnatomyModel
from services.site.qos import StreamKind
from services.site.site import Site


class AnatomySite:
    def __init__(self, site: Site) -> None:
        self.site = site
        self.model: AnatomyModel | None = None
        self._lock = threading.Lock()
        self._publisher = site.publisher(site.keys.anatomy_model, AnatomyModel, StreamKind.BULK)
        site.declare_latest(site.keys.anatomy_latest, self.current)

    def current(self) -> AnatomyModel | None:
        with self._lock:
            return self.model

    def set_model(self, model: AnatomyModel) -> AnatomyModel:
        """Stamp the model as this site's stream message, publish it and keep it for queries."""
        fields = {
            k: v for k, v in model.__dict__.items() if k not in ("epoch", "seq", "send_time_ns")
        }
        published = self._publisher.publish(**fields)
        with self._lock:
            self.model = published
        self.site.publish_settings(model_id=published.model_id, subject_id=published.subject_id)
        return published
