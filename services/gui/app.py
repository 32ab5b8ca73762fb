"""The viser edge: builds the GUI once, then draws each Snapshot at display rate.

Everything it draws comes from the pure modules; this file only maps descriptions onto
viser handles (scene nodes, panels) and the operator's gizmo and clutch onto GuiInput.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import viser

from schemas.jpeg import decode_image
from services.exam.points import SHORT_NAMES
from services.gui import colours
from services.gui.anatomy_scene import anatomy_nodes
from services.gui.exam_progress import ExamProgress
from services.gui.feed import CAMERAS, GuiFeed, Snapshot
from services.gui.panel_text import (
    MissRate,
    exam_text,
    force_text,
    link_text,
    rtt_us,
    ultrasound_text,
    validity_gauge,
    vf_text,
)
from services.gui.probe_scene import CORRECTION_SHOWN_MM, active_cones, probe_nodes
from services.gui.top_down import top_down_camera

ROBOT_SIDE_VIEW = ((0.1, -0.75, 0.85), (1.05, 0.0, 0.4))
"""Default camera (position, look-at): behind and beside the robot, looking at the chest."""


def _box_dims() -> tuple[float, float, float]:
    # TCP x is the image lateral direction (the 40 mm of the array), y the 10 mm, z the axis.
    return (0.040, 0.010, 0.060)


NUDGE_M = 0.005
NUDGES = {
    "-x": (-1, 0, 0), "+x": (1, 0, 0), "-y": (0, -1, 0),
    "+y": (0, 1, 0), "-z": (0, 0, -1), "+z": (0, 0, 1),
}  # fmt: skip
IMAGE_PERIOD_S = 0.1
"""The ultrasound image is shown at 10 Hz at most (a browser's share of a small machine)."""


def _set(handle, content: str) -> None:
    """Send a panel's text only when it changed (every change is a websocket message)."""
    if handle.content != content:
        handle.content = content


def _long(name: str) -> str:
    """The exam's long point name (events and models may use R2 or right_ics2_mcl)."""
    return SHORT_NAMES.get(name.upper(), name)


class GuiApp:
    def __init__(self, server: viser.ViserServer, feed: GuiFeed, budget_s: float = 120.0):
        self.server = server
        self.feed = feed
        self.progress = ExamProgress(budget_s=budget_s)
        self.frames = 0
        self._state_key = feed.site.keys.follower_state
        self._leader_stats = None
        self._camera_seq: dict[int, int] = {}
        self._us_seq = -1
        self._us_shown = 0.0
        self._drawn: tuple | None = None
        self.misses = MissRate()
        self._clutch_was = False
        self._points: dict[str, viser.IcosphereHandle] = {}
        self._anatomy: list = []
        self._build_scene()
        self._build_panels()
        server.on_client_connect(self._on_connect)

    # -- construction ----------------------------------------------------------------------
    def _build_scene(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.add_frame("/world", axes_length=0.15, axes_radius=0.004)
        dims = _box_dims()
        below = (0.0, 0.0, -dims[2] / 2)  # the body lies behind the face (−z of the TCP)
        self.probe = scene.add_frame("/probe", axes_length=0.05, axes_radius=0.002)
        scene.add_box("/probe/body", colours.PROBE, dims, position=below)
        self.reference = scene.add_frame("/reference", axes_length=0.04, axes_radius=0.0015)
        scene.add_box(
            "/reference/ghost", colours.REFERENCE_GHOST, dims, opacity=0.3, position=below
        )
        self.constrained = scene.add_frame(
            "/constrained", axes_length=0.03, axes_radius=0.002, origin_color=colours.CONSTRAINED
        )
        self.force = scene.add_arrows(
            "/force", np.zeros((1, 2, 3), np.float32), colours.FORCE,
            shaft_radius=0.002, head_radius=0.005, head_length=0.01,
        )  # fmt: skip
        self.correction = scene.add_arrows(
            "/fixtures/correction", np.zeros((1, 2, 3), np.float32), colours.CONSTRAINED,
            shaft_radius=0.0012, head_radius=0.003, head_length=0.006,
        )  # fmt: skip
        self.cones = {
            i: scene.add_mesh_simple(
                f"/fixtures/cone_{'xyz'[i]}",
                np.zeros((3, 3), np.float32),
                np.array([[0, 1, 2]], np.int32),
                color=colours.CONE_AXES[i],
                opacity=0.45,
                side="double",
                visible=False,
            )
            for i in range(3)
        }
        self.gizmo = scene.add_transform_controls("/operator/gizmo", scale=0.12, line_width=2.0)

    def _build_panels(self) -> None:
        gui = self.server.gui
        gui.add_markdown("**pleura** — teleoperated lung ultrasound")
        with gui.add_folder("Link and fixtures"):
            self.vf_md = gui.add_markdown("VF: -")
            self.link_md = gui.add_markdown("link: -")
            self.force_md = gui.add_markdown("force: -")
        with gui.add_folder("Operator"):
            self.clutch = gui.add_checkbox(
                "Clutch (gizmo drives the probe)", False,
                hint="Engage, then drag the gizmo; the probe follows it from where it is.",
            )  # fmt: skip
            self.nudge = gui.add_button_group("Nudge gizmo 5 mm", list(NUDGES))
            self.nudge.on_click(lambda event: self.nudge_gizmo(event.target.value))
            self.top_down = gui.add_checkbox("Top-down view (reference axes)", False)
            self.reset_view = gui.add_button("View from the robot side")
            self.reset_view.on_click(lambda event: self._robot_side_view(event.client))
        with gui.add_folder("Ultrasound"):
            self.us_image = gui.add_image(np.zeros((64, 80, 3), np.uint8), label="B-mode")
            self.us_gauge = gui.add_progress_bar(0.0, color="red")
            self.us_md = gui.add_markdown("ultrasound: no frame")
        with gui.add_folder("Cameras"):
            self.camera_images = {
                i: gui.add_image(np.zeros((60, 80, 3), np.uint8), label=f"tripod {i}")
                for i in range(CAMERAS)
            }
        with gui.add_folder("Exam"):
            self.exam_bar = gui.add_progress_bar(0.0, color="blue")
            self.exam_md = gui.add_markdown("exam: not started")

    def nudge_gizmo(self, which: str) -> None:
        """Move the gizmo 5 mm along a base axis, `which` one of the nudge buttons ("+x",
        "-z", ...): what a click on one does (fine positioning without dragging)."""
        step = np.asarray(NUDGES[which], float) * NUDGE_M
        self.gizmo.position = tuple(np.asarray(self.gizmo.position, float) + step)

    def _on_connect(self, client: viser.ClientHandle) -> None:
        self._robot_side_view(client)

    def _robot_side_view(self, client: viser.ClientHandle | None) -> None:
        if client is None:
            return
        position, look_at = ROBOT_SIDE_VIEW
        with client.atomic():
            client.camera.position = position
            client.camera.look_at = look_at
            client.camera.up_direction = (0.0, 0.0, 1.0)

    # -- per frame ---------------------------------------------------------------------------
    def step(self) -> Snapshot:
        snap = self.feed.poll()
        now = time.monotonic_ns()
        if snap.model is not None:
            self._draw_model(snap.model)
        for event in snap.events:
            self.progress.on_event(event, now)
        self._leader_stats = snap.leader_stats or self._leader_stats
        state = snap.state
        if state is not None:
            self._draw_probe(snap)
            self._drive_gizmo(state)
        rtt = rtt_us(self._leader_stats, self._state_key)
        if snap.follower_stats is not None:
            self.misses.add(snap.follower_stats)
        _set(self.vf_md, vf_text(snap.vf))
        _set(self.link_md, link_text(state, rtt, self.misses.percent))
        _set(self.force_md, force_text(state))
        self._draw_ultrasound(snap)
        self._draw_cameras(snap)
        self._draw_exam(now)
        self.frames += 1
        return snap

    def _draw_model(self, model) -> None:
        for handle in self._anatomy:
            handle.remove()
        self._anatomy, self._points = [], {}
        meshes, points = anatomy_nodes(model)
        scene = self.server.scene
        for mesh in meshes:
            self._anatomy.append(
                scene.add_mesh_simple(
                    mesh.name, mesh.vertices, mesh.faces, color=mesh.colour,
                    opacity=mesh.opacity if mesh.opacity < 1 else None,
                    side="double", cast_shadow=False, receive_shadow=False,
                )
            )  # fmt: skip
        for point in points:
            handle = scene.add_icosphere(
                point.name, radius=0.008, color=colours.EXAM_POINT, position=point.position
            )
            self._points[point.label] = handle
            self._anatomy.append(handle)
            self._anatomy.append(
                scene.add_label(point.name + "/label", point.label, position=(0.0, 0.0, 0.02))
            )

    def _draw_probe(self, snap: Snapshot) -> None:
        nodes = probe_nodes(snap.state)
        cones = {c.axis_index: c for c in active_cones(snap.state, snap.vf)}
        key = (nodes, tuple(sorted(cones)))
        if key == self._drawn:
            return  # a still probe: nothing to send
        self._drawn = key
        with self.server.atomic():
            for handle, pose in (
                (self.probe, nodes.measured),
                (self.reference, nodes.reference),
                (self.constrained, nodes.constrained),
            ):
                handle.position, handle.wxyz = pose.position, pose.wxyz
            self.force.points = np.array([[nodes.force_from, nodes.force_to]], np.float32)
            self.force.visible = nodes.force_n > 0.2
            self.correction.points = np.array(
                [[nodes.correction_from, nodes.correction_to]], np.float32
            )
            self.correction.visible = nodes.correction_mm > CORRECTION_SHOWN_MM
            for i, handle in self.cones.items():
                cone = cones.get(i)
                if cone is not None:
                    handle.vertices, handle.faces = cone.vertices, cone.faces
                handle.visible = cone is not None
        if self.top_down.value:
            position, look_at, up = top_down_camera(nodes.reference.position, nodes.reference.wxyz)
            for client in self.server.get_clients().values():
                with client.atomic():
                    client.camera.position = tuple(position)
                    client.camera.look_at = tuple(look_at)
                    client.camera.up_direction = tuple(up)

    def _drive_gizmo(self, state) -> None:
        """Clutch off: the gizmo sits on the measured probe (so engaging never jumps)."""
        clutch = bool(self.clutch.value)
        if not clutch:
            measured = probe_nodes(state).measured
            if (tuple(self.gizmo.position), tuple(self.gizmo.wxyz)) != (
                measured.position,
                measured.wxyz,
            ):
                self.gizmo.position, self.gizmo.wxyz = measured.position, measured.wxyz
        self.feed.send_input(self.gizmo.position, self.gizmo.wxyz, clutch)
        self._clutch_was = clutch

    def _draw_ultrasound(self, snap: Snapshot) -> None:
        frame = snap.ultrasound
        self.us_md.content = ultrasound_text(frame)
        gauge = validity_gauge(frame)
        self.us_gauge.value = gauge
        self.us_gauge.color = (
            "green" if frame is not None and frame.valid else ("yellow" if gauge >= 50 else "red")
        )
        if frame is not None and frame.seq != self._us_seq:
            self._us_seq = frame.seq
            image = np.asarray(frame.image, np.uint8)
            self.us_image.image = np.repeat(image[:, :, None], 3, axis=2)

    def _draw_cameras(self, snap: Snapshot) -> None:
        for i, frame in snap.cameras.items():
            if self._camera_seq.get(i) != frame.seq:
                self._camera_seq[i] = frame.seq
                self.camera_images[i].image = decode_image(frame.data)

    def _draw_exam(self, now: int) -> None:
        fraction = round(100.0 * self.progress.fraction_done())
        if self.exam_bar.value != fraction:
            self.exam_bar.value = fraction
        _set(self.exam_md, exam_text(self.progress, now).replace("\n", "  \n"))
        current = self.progress.current
        done = {_long(p.name) for p in self.progress.points if p.outcome == "valid"}
        for name, handle in self._points.items():
            colour = colours.EXAM_POINT
            if current is not None and _long(current.name) == _long(name):
                colour = colours.EXAM_POINT_CURRENT
            elif _long(name) in done:
                colour = colours.EXAM_POINT_DONE
            if handle.color != colour:
                handle.color = colour

    def run(self, stop: threading.Event, rate_hz: float = 30.0) -> None:
        period = 1.0 / rate_hz
        next_t = time.monotonic()
        while not stop.is_set():
            self.step()
            next_t = max(next_t + period, time.monotonic())
            stop.wait(max(0.0, next_t - time.monotonic()))
