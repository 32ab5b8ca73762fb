"""The GUI of a running leader in headless Chromium: it opens, draws the scene, shows live
values, and its gizmo (clutch ticked, nudged from the page) moves the follower's reference.

Every site is a process: follower (analytic chest), ultrasound (phantom), leader with the
browser device and its GUI child. Needs Debian `chromium` + `chromium-driver` and selenium
(`make system-deps` as root, the dev extra); skipped otherwise.
"""

from __future__ import annotations

import re
import shutil

import numpy as np
import pytest
from PIL import Image
from pleura_testing import free_port, wait_for

from schemas import FollowerState, GuiInput
from services.demo.stack import SiteProcesses
from services.site.site import Site
from services.site.zenoh_config import TransportOptions

from .chromium import available, click_checkbox, click_text, headless_chromium, page_text

pytestmark = pytest.mark.skipif(available() is not None, reason=str(available()))

SESSION = "guibrowser"


def _scene_is_drawn(png, panel_width: int = 360) -> bool:
    """The 3D canvas (left of the panel) holds a drawing, not a blank background."""
    image = np.asarray(Image.open(png).convert("RGB"), float)
    canvas = image[:, : image.shape[1] - panel_width]
    background = np.median(canvas.reshape(-1, 3), axis=0)
    differs = np.abs(canvas - background).sum(axis=2) > 60
    return bool(differs.mean() > 0.002)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_the_gui_in_chromium_shows_live_values_and_drives_the_reference(tmp_path) -> None:
    gui_port = free_port()
    stack = SiteProcesses(tmp_path, SESSION)
    common = ["--session", SESSION]
    with stack:
        stack.start("follower", ["follower", *common, "--listen", stack.hub])
        stack.start("ultrasound", ["us", *common, *stack.peer_args, "--phantom", "--rate", "10"])
        leader = ["leader", *common, *stack.peer_args, "--device", "browser"]
        stack.start("leader", [*leader, "--gui", "--gui-port", str(gui_port)])
        assert stack.wait_alive(["follower", "leader", "ultrasound", "gui"], 120.0), stack.tail(
            "leader", 20
        )
        assert stack.wait_log("leader", f"GUI on http://localhost:{gui_port}", 30.0)
        options = TransportOptions(connect=[stack.hub], listen=["tcp/127.0.0.1:0"])
        with Site("observer", SESSION, options, stats_period_s=0) as observer:
            states = observer.subscribe_latest(observer.keys.follower_state, FollowerState)
            inputs = observer.subscribe_latest(observer.keys.leader_gui_input, GuiInput)
            driver, profile = headless_chromium()
            try:
                driver.get(f"http://127.0.0.1:{gui_port}/")
                live = re.compile(r"RTT \d+\.\d ms.*?")

                def panels_live() -> bool:
                    text = page_text(driver)
                    return bool(
                        live.search(text) and "VF: " in text and "ultrasound: no frame" not in text
                        and "ultrasound:" in text and "mode: " in text
                    )  # fmt: skip

                assert wait_for(panels_live, 150.0, 1.0), page_text(driver)[-800:]
                text = page_text(driver)
                assert re.search(r"VF: (ON|OFF)", text)
                png = tmp_path / "gui.png"
                driver.save_screenshot(str(png))
                assert _scene_is_drawn(png), f"blank canvas, see {png}"
                start = states.latest()
                assert start is not None
                x0 = start.message.reference_position[0]
                assert click_checkbox(driver, "Clutch"), "no clutch checkbox"

                def clutch_sent() -> bool:
                    got = inputs.latest()
                    return got is not None and got.message.clutch

                assert wait_for(clutch_sent, 30.0, 0.2), "the GUI did not send the clutch"
                g0 = inputs.latest().message.position[0]
                for _ in range(4):  # 4 × 5 mm toward the robot (away from the patient)
                    before = inputs.latest().message.position[0]
                    assert click_text(driver, "button", "-x")

                    def nudged(before: float = before) -> bool:
                        return inputs.latest().message.position[0] < before - 0.001

                    wait_for(nudged, 10.0, 0.1)  # the click taken (checked below, all four)
                assert wait_for(lambda: inputs.latest().message.position[0] < g0 - 0.015, 30.0)

                def moved() -> bool:
                    now = states.latest()
                    return now is not None and now.message.reference_position[0] < x0 - 0.012

                now = states.latest
                assert wait_for(moved, 60.0, 0.2), (
                    x0,
                    now().message.mode,
                    now().message.link_quality,
                )
                # (a loaded machine may hold the follower for a moment on a late command)
                assert wait_for(lambda: states.latest().message.mode == "engaged", 10.0)
                driver.save_screenshot(str(tmp_path / "gui_moved.png"))
            finally:
                driver.quit()
                shutil.rmtree(profile, ignore_errors=True)
        codes = stack.stop()
    assert codes["leader"] in (0, -15), stack.tail("leader", 20)
