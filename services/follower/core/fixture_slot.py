"""The virtual fixtures in the follower's reference-filter slot, with glitch-free reloads.

A new AnatomyModel's fixture geometry (topology, triangle index, interior map: seconds of
numpy work) is built in a worker *process*, so the 1 kHz loop's interpreter never runs it; the
loop only loads the shipped arrays and swaps them in between two cycles. How the arrays come
back is the slot's `transfer` (a `GeometryTransfer`): the follower site's
`geometry_files.GeometryFiles` writes them to files the loop's process memory-maps, so
nothing large is copied in the loop's process. Until a model arrives, and while the fixtures
are switched off (the paper's baseline), the slot passes the reference through.
"""

from __future__ import annotations

import hashlib
import logging
import multiprocessing as mp
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any, Protocol

import numpy as np

from schemas import AnatomyModel, encode
from services.vf import (
    DEFAULT_SOLVER,
    FixtureGeometry,
    VFParams,
    VFResult,
    VirtualFixtures,
    warm_up,
)

log = logging.getLogger("pleura.follower.vf")


def background_priority() -> None:
    """The worker yields to the site. It is spawned from the follower's SCHED_FIFO thread
    and would inherit that class, and a build of several seconds at the loop's priority
    starves it; back to ordinary scheduling, niced, after the leader, recorder and the rest."""
    if hasattr(os, "sched_setscheduler"):
        try:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            pass
    os.nice(10)


class GeometryTransfer(Protocol):
    """How a geometry built in the worker process reaches the loop's process."""

    build: Callable[[bytes, VFParams, Any], Any]
    """Worker side, (model payload, params, destination) -> what `receive` takes; it is
    sent to the worker process, so a module-level function."""

    def destination(self, digest: str) -> Any:
        """Where the worker puts one model's geometry (picklable)."""
        ...

    def receive(self, built: Any) -> FixtureGeometry:
        """The loop's process side: the geometry from what `build` returned."""
        ...

    def close(self) -> None:
        """Release what the transfers used."""
        ...


def _noop() -> None:
    return None


class FixtureSlot:
    """Reference filter: fixtures when a model is loaded and VF is on, else pass-through."""

    def __init__(
        self,
        params: VFParams | None = None,
        solver: str = DEFAULT_SOLVER,
        enabled: bool = True,
        transfer: GeometryTransfer | None = None,
    ) -> None:
        self.params = params or VFParams()
        self.transfer = transfer
        """Brings worker-built geometries back (None: only `load_geometry` loads)."""
        self.solver = solver
        self.enabled = enabled
        warm_up()  # the kernels compile now, not in the cycle that swaps the first model in
        self.fixtures: VirtualFixtures | None = None
        self.last: VFResult | None = None
        self.model_id = ""
        self.swaps = 0
        self.build_s: float | None = None
        self._pending: FixtureGeometry | None = None
        self._lock = threading.Lock()
        self._executor: ProcessPoolExecutor | None = None
        self._last_digest = ""
        self._closing = False
        self.rejected_models = 0

    # -- model loading (any thread) ------------------------------------------------------
    def start_worker(self) -> Future:
        """Spawn the worker process now (before the loop runs): spawning and its imports
        are not for the loop's time."""
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                1, mp_context=mp.get_context("spawn"), initializer=background_priority
            )
        return self._executor.submit(_noop)

    def load_model(self, model: AnatomyModel) -> Future:
        """Build `model`'s geometry in the worker process; it is swapped in when ready."""
        return self.load_payload(encode(model))

    def load_payload(self, payload: bytes) -> Future | None:
        """The same from an encoded AnatomyModel as it came off the wire: decoding and
        validating megabytes of mesh happen in the worker too. None: already loaded."""
        transfer = self.transfer
        if transfer is None:
            raise RuntimeError("this FixtureSlot has no transfer for worker-built geometries")
        digest = hashlib.blake2b(payload, digest_size=16).hexdigest()  # releases the GIL
        if digest == self._last_digest:
            return None
        self._last_digest = digest
        self.start_worker()
        assert self._executor is not None
        started = time.monotonic()
        destination = transfer.destination(digest)
        future = self._executor.submit(transfer.build, payload, self.params, destination)

        def done(f: Future) -> None:
            try:
                geometry = transfer.receive(f.result())
            except Exception as exc:  # a bad model must not take the follower down
                if self._closing:
                    return
                self.rejected_models += 1
                log.error("anatomy model refused, fixtures unchanged: %s", exc)
                return
            self.build_s = time.monotonic() - started
            with self._lock:
                self._pending = geometry
            log.info("fixtures of model %s ready in %.1f s", geometry.model_id, self.build_s)

        future.add_done_callback(done)
        return future

    def load_geometry(self, geometry: FixtureGeometry) -> None:
        with self._lock:
            self._pending = geometry

    def close(self) -> None:
        self._closing = True
        if self._executor is not None:
            # The worker holds no state worth waiting for: end it, so the site exits at once.
            for process in list(getattr(self._executor, "_processes", {}).values()):
                process.terminate()
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None
        if self.transfer is not None:
            self.transfer.close()

    # -- the 1 kHz side ----------------------------------------------------------------------
    def _swap_in(self, position: tuple[float, float, float], orientation: Any) -> None:
        with self._lock:
            geometry, self._pending = self._pending, None
        if geometry is None:
            return
        if self.fixtures is None:
            self.fixtures = VirtualFixtures(geometry, self.params, solver=self.solver)
            self.fixtures.reset(position, tuple(orientation))
        else:
            self.fixtures.swap_geometry(geometry)
        self.model_id = geometry.model_id
        self.swaps += 1

    def reset(self, position: np.ndarray, orientation: Any) -> None:
        if self.fixtures is not None:
            self.fixtures.reset(tuple(float(v) for v in position), tuple(orientation))

    def __call__(
        self, position: np.ndarray, orientation: Any, dynamics: Any, now_ns: int
    ) -> tuple[np.ndarray, Any]:
        p = (float(position[0]), float(position[1]), float(position[2]))
        if self._pending is not None:
            self._swap_in(p, orientation)
        fixtures = self.fixtures
        if fixtures is None:
            self.last = None
            return position, orientation
        fixtures.enabled = self.enabled
        result = fixtures.step(p, tuple(orientation), now_ns * 1e-9)
        self.last = result
        return np.asarray(result.position, dtype=float), tuple(result.orientation)
