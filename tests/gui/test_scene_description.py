"""The GUI's pure scene and panel descriptions, from messages alone (no browser, no Zenoh)."""

from __future__ import annotations

import numpy as np

import schemas as s
from services.geometry import so3
from services.gui import colours
from services.gui.anatomy_scene import SKIN_OPACITY, anatomy_nodes
from services.gui.exam_progress import ExamProgress
from services.gui.panel_text import (
    MissRate,
    exam_text,
    link_text,
    rtt_us,
    ultrasound_text,
    validity_gauge,
    vf_text,
)
from services.gui.probe_scene import (
    CONE_HALF_ANGLE_RAD,
    active_cones,
    cone_mesh,
    probe_nodes,
)
from services.gui.top_down import top_down_camera

HEADER = {"epoch": 1, "seq": 1, "send_time_ns": 1}


def test_anatomy_skin_is_transparent_and_ribs_salmon(messages) -> None:
    model = messages["pleura.AnatomyModel"]
    meshes, points = anatomy_nodes(model)
    skin, *tubes = meshes
    assert skin.opacity == SKIN_OPACITY < 1.0 and skin.vertices.shape[1] == 3
    assert len(tubes) == len(model.tubes)
    assert all(t.colour == colours.RIB_TUBE == (250, 128, 114) for t in tubes)
    assert [p.label for p in points] == [p.name for p in model.exam_points]


def test_probe_reference_constrained_and_force(messages) -> None:
    state = messages["pleura.FollowerState"].model_copy(
        update={"reference_position": (0.6, 0.0, 0.4), "wrench": (0.0, 0.0, 5.0, 0, 0, 0)}
    )
    nodes = probe_nodes(state)
    assert nodes.measured.position == state.tcp_position
    assert nodes.reference.position == (0.6, 0.0, 0.4)
    assert nodes.force_n == 5.0
    assert np.allclose(np.subtract(nodes.force_to, nodes.force_from), (0, 0, 0.05))
    # the fixtures' correction: from the operator's reference to the constrained position
    assert nodes.correction_from == (0.6, 0.0, 0.4)
    assert nodes.correction_to == state.constrained_position
    moved = np.subtract(state.constrained_position, (0.6, 0.0, 0.4))
    assert nodes.correction_mm == round(1e3 * float(np.linalg.norm(moved)), 1)
    still = probe_nodes(state.model_copy(update={"reference_position": state.constrained_position}))
    assert still.correction_mm == 0.0  # nothing violated: the arrow is hidden


def test_cones_only_while_active_with_the_axis_colours(messages) -> None:
    state = messages["pleura.FollowerState"]
    vf = messages["pleura.VFStatus"]
    assert active_cones(state, vf.model_copy(update={"orientation_active": False})) == []
    assert active_cones(state, None) == []
    on = vf.model_copy(update={"orientation_active": True, "active_cones": [0, 2]})
    cones = active_cones(state, on)
    assert [c.axis_index for c in cones] == [0, 2]
    assert [c.colour for c in cones] == [(230, 40, 40), (40, 80, 230)]  # red x, blue z
    off = on.model_copy(update={"enabled": False})
    assert active_cones(state, off) == []
    # without an ideal frame the cone opens about the constrained frame's axis with the
    # fixture's half-angle; with one, about the ideal frame's axis
    apex = np.asarray(state.constrained_position)
    for status, frame in ((on.model_copy(update={"ideal_orientation": None}),
                           state.constrained_orientation),
                          (on.model_copy(update={"ideal_orientation": (0.0, 1.0, 0.0, 0.0)}),
                           (0.0, 1.0, 0.0, 0.0))):  # fmt: skip
        axis = so3.to_matrix_array(frame)[:, 2]
        rim = active_cones(state, status)[1].vertices[1:] - apex
        angles = np.arccos(rim @ axis / np.linalg.norm(rim, axis=1))
        assert np.allclose(angles, CONE_HALF_ANGLE_RAD, atol=1e-5)


def test_cone_mesh_faces_index_its_vertices() -> None:
    v, f = cone_mesh(np.zeros(3), np.array([0, 0, 1.0]), 0.4, 0.05, segments=12)
    assert v.shape == (13, 3) and f.shape == (12, 3) and f.max() == 12


def test_panel_text(messages) -> None:
    vf = messages["pleura.VFStatus"]
    assert vf_text(None) == "VF: no status"
    assert vf_text(vf.model_copy(update={"enabled": False})) == "VF: OFF"
    assert "position (ribs 203)" in vf_text(vf)
    state = messages["pleura.FollowerState"]
    key = "pleura/x/follower/state"
    stats = s.LinkStatistics(
        **HEADER,
        site="leader",
        streams=[s.StreamStatistics(key=key, rtt_us_p50=1500.0, rtt_us_p99=4000.0)],
    )
    rtt = rtt_us(stats, key)
    assert rtt == (1500.0, 4000.0)
    assert rtt_us(stats, "other") is None
    text = link_text(state, rtt, 0.05)
    assert "link: good" in text and "RTT 1.5 ms" in text and "0.05 %" in text
    frame = messages["pleura.UltrasoundFrame"]
    assert "VALID" in ultrasound_text(frame)
    assert validity_gauge(frame) == 100.0
    half = frame.model_copy(update={"pleura_visible_fraction": 0.4})
    assert validity_gauge(half) == 50.0
    assert validity_gauge(frame.model_copy(update={"in_contact": False})) == 0.0


def test_miss_rate_over_the_last_window() -> None:
    rate = MissRate()
    rate.add(s.LinkStatistics(**HEADER, site="f", loop_cycles=1000, loop_deadline_misses=50))
    assert rate.percent is None
    rate.add(s.LinkStatistics(**HEADER, site="f", loop_cycles=2000, loop_deadline_misses=51))
    assert rate.percent == 0.1


def _event(kind: str, point: str | None = None, **values: float) -> s.ExamEvent:
    return s.ExamEvent(**HEADER, site="leader", kind=kind, point=point, values=values)


def test_exam_progress_and_timer() -> None:
    progress = ExamProgress(budget_s=120.0)
    assert exam_text(progress, 0) == "exam: not started"
    progress.on_event(_event("exam.started", points=2), 0)
    progress.on_event(_event("exam.point_started", "R2", index=0), 0)
    assert progress.current.name == "R2"
    assert progress.point_elapsed_s(int(3.5e9)) == 3.5
    assert "R2:   3.5 s of 120 s" in exam_text(progress, int(3.5e9))
    progress.on_event(_event("exam.valid_acquisition", "R2", time_to_valid_s=30.0), int(30e9))
    progress.on_event(_event("exam.point_started", "L4", index=1), int(30e9))
    assert progress.fraction_done() == 0.5
    progress.on_event(_event("exam.point_failed", "L4"), int(150e9))
    progress.on_event(_event("exam.finished", total_s=270.0), int(150e9))
    text = exam_text(progress, int(151e9))
    assert progress.state == "finished" and progress.fraction_done() == 1.0
    assert "R2: valid 30.0 s" in text and "L4: failed 120.0 s" in text and "total 270.0" in text


def test_a_gui_joining_mid_exam_counts_from_the_point_it_sees() -> None:
    progress = ExamProgress()
    progress.on_event(_event("exam.point_started", "L2", index=2), 10)
    assert progress.state == "running" and progress.total_points == 3


def test_top_down_view_looks_down_the_reference_z_with_x_up() -> None:
    q = (np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0)  # z of the probe along +x of the base
    position, look_at, up = top_down_camera((1.0, 0.0, 0.4), q, 0.3)
    assert np.allclose(look_at, (1.0, 0.0, 0.4))
    assert np.allclose(position, (0.7, 0.0, 0.4))
    assert np.allclose(up, so3.to_matrix_array(q)[:, 0])
