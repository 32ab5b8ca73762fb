"""The camera site: the follower's tripod views, rendered from its newest joint state.

Runs beside the follower (its own process, low priority) and never talks to the 1 kHz loop:
it takes the newest FollowerState from Zenoh's ring (no Python work per 1 kHz sample),
renders one camera per tick in turn and publishes it JPEG-compressed on
`follower/camera/{i}`. While the arm stands still a view is re-sent once a second only.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from schemas import CameraFrame, FollowerState
from schemas.jpeg import encode_jpeg
from services.cameras.scene_renderer import SceneRenderer
from services.cameras.viewpoints import TripodView, intrinsics
from services.geometry import so3
from services.site.qos import StreamKind
from services.site.site import Site

REFRESH_S = 1.0
"""A view of a still arm is re-sent this often, so a late joiner sees it soon."""


class CameraSite:
    def __init__(
        self,
        site: Site,
        renderer: SceneRenderer,
        views: list[TripodView],
        q0: np.ndarray,
        rate_hz: float = 10.0,
        quality: int = 80,
    ) -> None:
        self.site = site
        self.renderer = renderer
        self.views = views
        self.rate_hz = rate_hz
        self.quality = quality
        self.published = 0
        self.render_ms: list[float] = []
        self._q = np.asarray(q0, float)
        self._seq = 0
        self._state = site.subscribe_latest(site.keys.follower_state, FollowerState)
        self._publishers = [
            site.publisher(site.keys.follower_camera(i), CameraFrame, StreamKind.BULK)
            for i in range(len(views))
        ]
        self._sent: list[tuple[np.ndarray | None, float]] = [(None, 0.0)] * len(views)
        self._k = intrinsics(renderer.width, renderer.height, renderer.fovy_deg)
        self._stop = threading.Event()

    def tick(self, index: int) -> bool:
        """Render and publish view `index` if the arm moved or it is due; True if sent."""
        received = self._state.latest()
        if received is not None:
            self._q = np.asarray(received.message.q, float)
            self._seq = received.message.seq
        last_q, last_t = self._sent[index]
        now = time.monotonic()
        still = last_q is not None and np.allclose(last_q, self._q, atol=1e-4)
        if still and now - last_t < REFRESH_S:
            return False
        view = self.views[index]
        t0 = time.perf_counter()
        self.renderer.set_joints(self._q)
        rgb = self.renderer.render(view)
        data = encode_jpeg(rgb, self.quality)
        self.render_ms.append((time.perf_counter() - t0) * 1e3)
        self._publishers[index].publish(
            camera=view.name,
            format="jpeg",
            width=self.renderer.width,
            height=self.renderer.height,
            data=np.frombuffer(data, np.uint8),
            position=tuple(float(v) for v in view.position()),
            orientation=so3.from_matrix_array(view.rotation()),
            intrinsics=self._k,
            state_seq=self._seq,
        )
        self._sent[index] = (self._q.copy(), now)
        self.published += 1
        return True

    def run(self, duration_s: float | None = None) -> None:
        """One view per tick at `rate_hz` (so each view at rate_hz / number of views)."""
        period = 1.0 / self.rate_hz
        start = time.monotonic()
        k = 0
        while not self._stop.is_set():
            if duration_s is not None and time.monotonic() - start >= duration_s:
                break
            self.tick(k % len(self.views))
            k += 1
            next_t = start + k * period
            delay = next_t - time.monotonic()
            if delay < 0:  # rendering took longer than a tick: do not try to catch up
                start, k = time.monotonic(), 0
                delay = 0.0
            self._stop.wait(delay)

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self._state.undeclare()
        self.renderer.close()
