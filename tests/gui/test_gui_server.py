"""The GUI process's parts without a browser: the viser server serves its client, the scene
holds the expected nodes after one display frame, and the feed reads a live Zenoh session."""

from __future__ import annotations

import urllib.request

import numpy as np
import pytest
from pleura_testing import free_port, wait_for

import schemas as s
from schemas.jpeg import encode_jpeg
from services.gui.app import GuiApp
from services.gui.feed import GuiFeed, Snapshot
from services.site.site import Site

viser = pytest.importorskip("viser")


class FakeFeed:
    def __init__(self, snapshot: Snapshot) -> None:
        self.snapshot = snapshot
        self.inputs: list[tuple] = []
        self.site = type("S", (), {"keys": s.SessionKeys("fake")})()

    def poll(self) -> Snapshot:
        snap, self.snapshot = self.snapshot, Snapshot()
        return snap

    def send_input(self, position, wxyz, clutch) -> None:
        self.inputs.append((tuple(position), tuple(wxyz), clutch))


def _snapshot(messages) -> Snapshot:
    vf = messages["pleura.VFStatus"].model_copy(
        update={"orientation_active": True, "active_cones": [1]}
    )
    image = np.zeros((240, 320, 3), np.uint8)
    image[60:180, 80:240] = (200, 100, 50)
    camera = messages["pleura.CameraFrame"].model_copy(
        update={"data": np.frombuffer(encode_jpeg(image), np.uint8)}
    )
    return Snapshot(
        state=messages["pleura.FollowerState"],
        vf=vf,
        ultrasound=messages["pleura.UltrasoundFrame"],
        cameras={0: camera},
        model=messages["pleura.AnatomyModel"],
        events=[messages["pleura.ExamEvent"]],
    )


def test_the_scene_has_every_element_after_one_frame(messages) -> None:
    port = free_port()
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    try:
        feed = FakeFeed(_snapshot(messages))
        app = GuiApp(server, feed)  # type: ignore[arg-type]
        app.step()
        for name in ("/anatomy/skin", "/anatomy/ribs/left_3", "/anatomy/points/R2", "/probe",
                     "/reference", "/reference/ghost", "/constrained", "/force",
                     "/fixtures/correction", "/operator/gizmo"):  # fmt: skip
            assert server.scene.get_handle_by_name(name) is not None, name
        assert app.cones[1].visible and not app.cones[0].visible and not app.cones[2].visible
        assert app.vf_md.content.startswith("VF: ON")
        assert "link: good" in app.link_md.content
        assert app.us_gauge.value == 100 and app.us_gauge.color == "green"
        assert "VALID" in app.us_md.content
        assert "R2" in app.exam_md.content
        # clutch off: the gizmo sits on the measured probe and the GUI says so
        assert feed.inputs[-1][2] is False
        assert np.allclose(feed.inputs[-1][0], messages["pleura.FollowerState"].tcp_position)
        app.clutch.value = True
        app.nudge_gizmo("+x")
        app.feed.snapshot = Snapshot(state=messages["pleura.FollowerState"])
        app.step()
        sent_p, _, clutch = feed.inputs[-1]
        assert clutch and np.isclose(
            sent_p[0], messages["pleura.FollowerState"].tcp_position[0] + 0.005
        )
        html = urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10).read().decode()
        assert "<html" in html.lower()
    finally:
        server.stop()


def test_the_feed_reads_a_live_session_and_sends_the_gizmo(hub_and_peer, messages) -> None:
    hub, peer = hub_and_peer
    with (
        Site("follower", "guifeed", hub, stats_period_s=0) as follower,
        Site("gui", "guifeed", peer, stats_period_s=0) as gui,
    ):
        inputs = follower.subscribe(follower.keys.leader_gui_input, s.GuiInput)
        feed = GuiFeed(gui)
        try:
            state = follower.publisher(follower.keys.follower_state, s.FollowerState)
            model = follower.publisher(follower.keys.anatomy_model, s.AnatomyModel)
            fields = messages["pleura.FollowerState"].model_dump(
                exclude={"epoch", "seq", "send_time_ns"}
            )
            got: dict = {}

            def seen() -> bool:
                state.publish(**fields)
                model.publish(messages["pleura.AnatomyModel"])
                snap = feed.poll()
                got["state"] = got.get("state") or snap.state
                got["model"] = got.get("model") or snap.model
                return got["state"] is not None and got["model"] is not None

            assert wait_for(seen, 10.0, 0.05)
            feed.send_input((0.1, 0.2, 0.3), (1.0, 0.0, 0.0, 0.0), True)
            assert wait_for(lambda: inputs.queued > 0, 5.0)
            assert inputs.drain()[-1].message.clutch
        finally:
            feed.close()
