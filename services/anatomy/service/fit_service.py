"""The anatomy site's fit queryable: `pleura/anatomy/fit`, answered at once with a job id.

A fit takes longer than Zenoh's query timeout, so a request is checked (captures present,
finite, in metres, a person in view), answered with a FitReply (job id, or the specific
error), and fitted on the site's worker thread. Progress goes to
`pleura/{session}/anatomy/progress/{job}`; the model to `pleura/{session}/anatomy/model`,
kept for `.../model/latest`. Results are cached by the hash of the request's captures, so the
same captures are fitted once. A bad request never stops the service.
"""

from __future__ import annotations

import hashlib
import logging
import queue
import threading
import uuid
from dataclasses import dataclass
from typing import Any

import zenoh

from schemas import (
    FIT,
    AnatomyModel,
    FitProgress,
    FitReply,
    FitRequest,
    PayloadError,
    decode,
    encode,
    encoding_for,
)
from services.site.qos import StreamKind
from services.site.site import Site

log = logging.getLogger("pleura.anatomy.fit")


def request_hash(request: FitRequest) -> str:
    """Same captures (and subject) → same hash, whatever the session."""
    digest = hashlib.blake2b(digest_size=16)
    digest.update(request.subject_id.encode())
    for capture in request.captures:
        digest.update(capture.camera_id.encode())
        for array in (capture.colour, capture.depth_m, capture.points):
            if array is not None:
                digest.update(memoryview(array.tobytes()))
        digest.update(repr((capture.intrinsics, capture.extrinsics)).encode())
    return digest.hexdigest()


@dataclass
class _Job:
    job_id: str
    request: FitRequest
    key: str
    scan: Any


class FitService:
    """Serves fit requests for every session on one anatomy site."""

    def __init__(self, site: Site, publish_model: Any, fitter: Any = None) -> None:
        """`publish_model(session, model)` publishes a finished model; `fitter(captures,
        subject_id, scan, progress)` fits (default: the full pipeline)."""
        self.site = site
        self.publish_model = publish_model
        self.fitter = fitter or _pipeline_fit
        self.cache: dict[str, AnatomyModel] = {}
        self.refused = 0
        self.completed = 0
        self._queries: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._work, name="fit-service", daemon=True)
        self._thread.start()
        site.session.declare_queryable(FIT, self._on_query)

    def close(self) -> None:
        self._stop.set()
        self._queries.put(None)
        self._thread.join(timeout=5)

    def _on_query(self, query: zenoh.Query) -> None:
        # Zenoh's delivery thread: hand the query over, never fit here.
        self._queries.put(query)

    def _reply(self, query: zenoh.Query, reply: FitReply) -> None:
        query.reply(FIT, encode(reply), encoding=zenoh.Encoding(encoding_for(FitReply)))
        query.drop()

    def _refuse(self, query: zenoh.Query, error: str) -> None:
        self.refused += 1
        log.warning("fit request refused: %s", error)
        self._reply(query, FitReply(accepted=False, error=error))

    def _work(self) -> None:
        while not self._stop.is_set():
            query = self._queries.get()
            if query is None:
                return
            try:
                job = self._accept(query)
            except Exception as exc:  # the service keeps serving whatever a request holds
                log.exception("fit request failed")
                self._refuse(query, f"internal error: {exc}")
                continue
            if job is not None:
                self._run(job)

    def _accept(self, query: zenoh.Query) -> _Job | None:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        if not payload:
            self._refuse(query, "empty request: send an encoded FitRequest as the payload")
            return None
        try:
            request = decode(payload, FitRequest)
        except PayloadError as exc:
            self._refuse(query, f"bad FitRequest ({exc.reason}): {exc}")
            return None
        assert isinstance(request, FitRequest)
        if not request.captures:
            self._refuse(query, "no captures in the request")
            return None
        key = request_hash(request)
        cached = self.cache.get(key)
        if cached is not None:
            job_id = f"cached-{key[:12]}"
            self._reply(query, FitReply(accepted=True, job_id=job_id, cache_hit=True))
            self.publish_model(request.session, cached)
            self._progress(request.session, job_id, "done", 1.0, "cached", done=True)
            return None
        from services.anatomy.capture.scan_preparation import BadCaptures, prepare_scan
        from services.anatomy.capture.segmentation import NoPersonFound

        try:
            scan = prepare_scan(request.captures)
        except (BadCaptures, NoPersonFound) as exc:
            self._refuse(query, f"{type(exc).__name__}: {exc}")
            return None
        job_id = uuid.uuid4().hex[:12]
        self._reply(query, FitReply(accepted=True, job_id=job_id))
        return _Job(job_id, request, key, scan)

    def _progress(
        self, session: str, job_id: str, stage: str, fraction: float, message: str = "",
        done: bool = False, error: str = "",
    ) -> None:  # fmt: skip
        keys = self.site.keys.__class__(session)
        publisher = self.site.publisher(keys.fit_progress(job_id), FitProgress, StreamKind.EVENT)
        publisher.publish(
            job_id=job_id,
            stage=stage,
            fraction=min(max(fraction, 0.0), 1.0),
            message=message,
            done=done,
            error=error,
        )

    def _run(self, job: _Job) -> None:
        session = job.request.session

        def progress(stage: str, fraction: float, message: str) -> None:
            self._progress(session, job.job_id, stage, fraction, message)

        try:
            model = self.fitter(job.request.captures, job.request.subject_id, job.scan, progress)
        except Exception as exc:
            log.exception("fit job %s failed", job.job_id)
            self._progress(session, job.job_id, "failed", 1.0, done=True, error=str(exc))
            return
        self.cache[job.key] = model
        self.completed += 1
        self.publish_model(session, model)
        self._progress(session, job.job_id, "done", 1.0, f"model {model.model_id}", done=True)


def _pipeline_fit(captures: Any, subject_id: str, scan: Any, progress: Any) -> AnatomyModel:
    from services.anatomy.fit.fit_pipeline import fit_anatomy

    return fit_anatomy(captures, subject_id, progress=progress).model
