"""One valid example of every registered message, for round-trip tests."""

from __future__ import annotations

import numpy as np

import schemas as s

HEADER = {"epoch": 2**62 + 5, "seq": 42, "send_time_ns": 123_456_789}
POSE = {"position": (0.5, -0.1, 0.4), "orientation": (1.0, 0.0, 0.0, 0.0)}


def _tube() -> s.RibTube:
    return s.RibTube(
        rib=3,
        side="left",
        vertices=np.random.default_rng(0).normal(size=(12, 3)).astype(np.float32),
        faces=np.arange(18, dtype=np.int32).reshape(6, 3) % 12,
        centre_line=np.zeros((4, 3), np.float32),
        mean_border_distance_m=0.006,
        major_axis_m=0.018,
        minor_axis_m=0.012,
    )


def examples() -> dict[str, s.Message]:
    q = [0.1, -0.2, 0.3, -1.2, 0.05, 0.9, 0.0]
    skin_v = np.random.default_rng(1).normal(size=(10, 3)).astype(np.float32)
    skin_f = np.array([[0, 1, 2], [2, 3, 4]], np.int32)
    normals = np.tile(np.array([[-1.0, 0, 0]], np.float32), (2, 1))
    return {
        "pleura.LeaderCommand": s.LeaderCommand(**HEADER, **POSE, engaged=True, buttons=3),
        "pleura.FollowerState": s.FollowerState(
            **HEADER,
            echo_epoch=7,
            echo_seq=41,
            echo_send_time_ns=99,
            q=q,
            dq=q,
            tau=q,
            tcp_position=POSE["position"],
            tcp_orientation=POSE["orientation"],
            wrench=(0.1, 0.2, 3.0, 0.0, 0.01, 0.0),
            reference_position=POSE["position"],
            reference_orientation=POSE["orientation"],
            constrained_position=POSE["position"],
            constrained_orientation=POSE["orientation"],
            mode="engaged",
            link_quality="good",
        ),
        "pleura.VFStatus": s.VFStatus(
            **HEADER, enabled=True, position_active=True, active_ribs=[203], active_cones=[2]
        ),
        "pleura.UltrasoundFrame": s.UltrasoundFrame(
            **HEADER,
            image=np.arange(12, dtype=np.uint8).reshape(3, 4),
            width_m=0.04,
            depth_m=0.07,
            probe_position=POSE["position"],
            probe_orientation=POSE["orientation"],
            in_contact=True,
            pleura_visible_fraction=0.9,
            valid=True,
        ),
        "pleura.AnatomyModel": s.AnatomyModel(
            **HEADER,
            model_id="abc123",
            subject_id="default",
            skin_vertices=skin_v,
            skin_faces=skin_f,
            skin_face_normals=normals,
            rib_direction=np.tile(np.array([[0, 1.0, 0]], np.float32), (2, 1)),
            tubes=[_tube()],
            exam_points=[
                s.ExamPoint(
                    name="R2",
                    side="right",
                    intercostal_space=2,
                    position=(0.6, -0.08, 1.35),
                    normal=(1.0, 0.0, 0.0),
                    rib_direction=(0.0, 1.0, 0.0),
                )
            ],
            parameters={"lambda": 3.0, "ribs": [1, 2, 3, 4, 5]},
            fit_metrics={"chamfer_mm": 4.2},
            timings_s={"fit": 7.5},
        ),
        "pleura.FitRequest": s.FitRequest(
            session="lab",
            subject_id="p1",
            captures=[
                s.Capture(
                    camera_id="cam0",
                    colour=np.zeros((2, 3, 3), np.uint8),
                    depth_m=np.full((2, 3), np.nan, np.float32),
                    intrinsics=[500.0, 0, 160, 0, 500.0, 120, 0, 0, 1],
                    extrinsics=[1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0],
                )
            ],
        ),
        "pleura.FitReply": s.FitReply(accepted=True, job_id="job-1"),
        "pleura.FitProgress": s.FitProgress(**HEADER, job_id="job-1", stage="shape", fraction=0.5),
        "pleura.ExamEvent": s.ExamEvent(
            **HEADER, site="leader", kind="exam.point_started", point="R2", values={"t_s": 1.5}
        ),
        "pleura.ExamResult": s.ExamResult(
            **HEADER,
            exam_id="exam-1",
            vf_enabled=True,
            operator="expert",
            seed=7,
            budget_s=120.0,
            miss_penalty_s=120.0,
            points=[
                s.PointResult(
                    name="right_ics2_mcl",
                    started_s=0.0,
                    time_to_valid_s=31.5,
                    failed=False,
                    scored_s=31.5,
                    time_in_contact_s=20.0,
                    vf_activations=3,
                    max_force_n=6.2,
                ),
                s.PointResult(name="left_ics4_mcl", started_s=31.5, failed=True, scored_s=240.0),
            ],
            total_s=271.5,
            failures=1,
        ),
        "pleura.LinkStatistics": s.LinkStatistics(
            **HEADER, site="follower", streams=[s.StreamStatistics(key="pleura/x/leader/cmd")]
        ),
        "pleura.NetworkSettings": s.NetworkSettings(
            **HEADER,
            site="follower",
            seed=3,
            rules=[
                s.LatencyRule(
                    key_expr="pleura/*/leader/cmd",
                    delay_ms=50,
                    jitter_ms=5,
                    burst=s.GilbertElliott(p_good_bad=0.01, p_bad_good=0.3),
                )
            ],
        ),
        "pleura.SiteSettings": s.SiteSettings(
            **HEADER,
            site="leader",
            session="lab",
            software_version="0.1.0",
            parameters={"rate_hz": 1000.0, "device": "figure-eight"},
        ),
        "pleura.VFSwitch": s.VFSwitch(**HEADER, enabled=False, source="cli"),
        "pleura.EStop": s.EStop(**HEADER, engaged=True, source="cli", reason="test"),
        "pleura.ClockTick": s.ClockTick(**HEADER, sim_time_ns=1_000_000, period_ns=1_000_000),
        "pleura.CameraFrame": s.CameraFrame(
            **HEADER,
            camera="tripod0",
            width=320,
            height=240,
            data=np.frombuffer(b"\xff\xd8\xff\xe0 not a real jpeg \xff\xd9", np.uint8),
            position=(-0.4, 1.1, 0.55),
            orientation=(1.0, 0.0, 0.0, 0.0),
            intrinsics=[290.0, 0, 160.0, 0, 290.0, 120.0, 0, 0, 1],
            state_seq=41,
        ),
        "pleura.GuiInput": s.GuiInput(**HEADER, **POSE, clutch=True),
        "pleura.ClockAck": s.ClockAck(**HEADER, site="leader", sim_time_ns=1_000_000),
    }
