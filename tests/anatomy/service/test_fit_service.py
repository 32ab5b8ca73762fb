"""The fit queryable over real Zenoh: bad requests get their specific error and the service
keeps serving; a good one gets a job id at once, progress, and the model on the session
(also to late joiners); the same captures again come from the cache."""

from __future__ import annotations

import time

import numpy as np
import pytest
from pleura_testing import wait_declarations, wait_for, wait_queryable
from pydantic import ValidationError

from schemas import (
    FIT,
    AnatomyModel,
    Capture,
    FitProgress,
    FitReply,
    FitRequest,
    decode,
    encode,
)
from services.anatomy.service.anatomy_site import AnatomySite
from services.anatomy.service.fit_service import FitService
from services.site.site import Site


def _ask(site: Site, payload: bytes) -> FitReply:
    replies = [r for r in site.session.get(FIT, payload=payload, timeout=60.0) if r.ok]
    assert replies, "no reply"
    return decode(replies[0].ok.payload.to_bytes(), FitReply)


@pytest.fixture
def service(hub_and_peer, body_model):
    from services.anatomy.fit.body_fit import FitConfig
    from services.anatomy.fit.fit_pipeline import fit_anatomy

    def small_fit(captures, subject_id, scan, progress):
        config = FitConfig(iteration_scale=0.2, progress=False)
        return fit_anatomy(captures, subject_id, body_model, config, progress=progress).model

    hub, peer = hub_and_peer
    with Site("anatomy", "fitz", hub, stats_period_s=0) as site:
        anatomy = AnatomySite(site)
        fits = FitService(site, lambda s, m: anatomy.set_model(m, s), fitter=small_fit)
        with Site("client", "fitz", peer, stats_period_s=0) as client:
            assert wait_for(lambda: len(client.session.info.peers_zid()) > 0)
            assert wait_queryable(client.session, FIT)
            yield client, fits
        fits.close()


def test_bad_requests_get_their_specific_error(service, capture) -> None:
    client, fits = service
    good = capture.captures[0]
    assert "empty request" in _ask(client, b"").error
    assert "malformed" in _ask(client, b"\xc1 not msgpack").error
    assert "no captures" in _ask(client, encode(FitRequest(session="fitz", subject_id="x"))).error

    def request(**change) -> bytes:
        fields = {k: getattr(good, k) for k in Capture.model_fields}
        fields.update(change)
        return encode(FitRequest(session="fitz", subject_id="x", captures=[Capture(**fields)]))

    nan_points = np.full((500, 3), np.nan, np.float32)
    reply = _ask(client, request(depth_m=None, colour=None, points=None))
    assert not reply.accepted and "neither depth nor points" in reply.error
    # NaN points never get as far as the service: the wire contract refuses them.
    with pytest.raises(ValidationError, match="non-finite"):
        Capture(**{**{k: getattr(good, k) for k in Capture.model_fields}, "points": nan_points})
    reply = _ask(client, request(depth_m=good.depth_m * 1000.0))
    assert not reply.accepted and "millimetres" in reply.error
    empty_room = np.where(np.isfinite(good.depth_m), 3.9, np.nan).astype(np.float32)
    reply = _ask(client, request(depth_m=empty_room))
    assert not reply.accepted and ("NoPersonFound" in reply.error or "few" in reply.error)
    assert fits.refused >= 6


def test_a_fit_is_a_job_with_progress_then_a_model_then_a_cache_hit(service, capture) -> None:
    client, fits = service
    progress = client.subscribe("pleura/fitz/anatomy/progress/*", FitProgress)
    models = client.subscribe(client.keys.anatomy_model, AnatomyModel)
    wait_declarations(client.session, fits.site.session)  # both known before the first
    payload = encode(FitRequest(session="fitz", subject_id="test", captures=capture.captures))
    t0 = time.monotonic()
    reply = _ask(client, payload)
    assert reply.accepted and reply.job_id and not reply.cache_hit
    assert time.monotonic() - t0 < 20  # answered before the fit, not after it
    assert wait_for(lambda: any(r.message.done for r in progress.peek()), 300.0)
    stages = [r.message.stage for r in progress.drain()]
    assert "body_fit" in stages and stages[-1] == "done"
    assert wait_for(lambda: models.latest() is not None, 10.0)
    model = models.latest().message
    assert model.subject_id == "test" and len(model.tubes) == 10
    late = client.query_latest(client.keys.anatomy_latest, AnatomyModel)
    assert late is not None and late.model_id == model.model_id
    again = _ask(client, payload)
    assert again.accepted and again.cache_hit
    assert fits.completed == 1
