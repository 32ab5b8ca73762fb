"""One exam point end to end: every site its own process, the virtual operator, real physics.

`pleura demo --points 1` runs the anatomy fit of the default patient, the follower on its
ground-truth skin with the fitted model's fixtures, the ultrasound, the leader's virtual
operator with the exam runner and the recorder. The probe must reach a valid acquisition with
a quasi-static contact force of at most 10 N per axis; the recording must hold every key of
the session and replay.
"""

from __future__ import annotations

import json
import signal
import subprocess
from pathlib import Path

import numpy as np
import ormsgpack
import pytest
from mcap.records import Channel, Message
from pleura_testing import CliProcess, free_port, wait_for
from pleura_testing import pleura_argv as pleura

from services.recorder.recovery import read_records


def read_topics(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    topics: dict[int, str] = {}
    out: dict[str, list[tuple[int, bytes]]] = {}
    for record in read_records(path):
        if isinstance(record, Channel):
            topics[record.id] = record.topic
        elif isinstance(record, Message):
            out.setdefault(topics[record.channel_id], []).append((record.log_time, record.data))
    return out


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory, default_patient_root: Path) -> Path:
    out = tmp_path_factory.mktemp("demo")
    (out / "subjects").mkdir()
    (out / "subjects" / "default").symlink_to(default_patient_root / "subjects" / "default")
    done = subprocess.run(
        pleura("demo", "--points", "1", "--out", str(out), "--session", "e2e", "--headless"),
        capture_output=True,
        text=True,
        cwd=out,
        timeout=900,
    )
    runs = sorted(out.glob("demo-*"))
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    assert runs, done.stdout
    return runs[-1]


@pytest.mark.timeout(1200)
def test_the_operator_reaches_a_valid_acquisition_with_bounded_force(demo_run: Path) -> None:
    result = json.loads((demo_run / "exam_result.json").read_text())
    (point,) = result["points"]
    assert point["name"] == "right_ics2_mcl"
    assert not point["failed"], result
    assert 0 < point["time_to_valid_s"] < result["budget_s"]
    # The 2 s rule held in contact; the leader tallies contact from the frames it received,
    # whose arrival jitters against the acquisition event, so allow some slack.
    assert point["time_in_contact_s"] >= 1.5
    topics = read_topics(demo_run / "demo.mcap")
    states = [ormsgpack.unpackb(data) for _, data in topics["pleura/e2e/follower/state"]]
    force = np.array([s["wrench"][:3] for s in states])
    kernel = np.ones(100) / 100  # 100 ms at 1 kHz: quasi-static, not the impacts
    smooth = np.stack([np.convolve(force[:, i], kernel, mode="valid") for i in range(3)], 1)
    assert np.abs(smooth).max() <= 10.0
    assert np.abs(smooth).max() > 1.0  # and the probe did press on the skin
    events = [ormsgpack.unpackb(d)["kind"] for _, d in topics["pleura/e2e/exam/events"]]
    for kind in ("exam.started", "exam.point_started", "exam.valid_acquisition", "exam.finished"):
        assert kind in events
    assert "us.valid_acquisition" in events
    for figure in ("probe_path.png", "fixtures.png"):  # the demo's figures were drawn
        assert (demo_run / figure).stat().st_size > 10_000


@pytest.mark.timeout(1200)
def test_the_recording_holds_every_key_of_the_session_and_replays(
    demo_run: Path, tmp_path: Path
) -> None:
    mcap = demo_run / "demo.mcap"
    keys = set(read_topics(mcap))
    sites = ["follower", "leader", "anatomy", "ultrasound", "recorder"]
    expected = {
        "pleura/e2e/leader/cmd",
        "pleura/e2e/follower/state",
        "pleura/e2e/follower/vf",
        "pleura/e2e/follower/us",
        "pleura/e2e/anatomy/model",
        "pleura/e2e/exam/events",
        "pleura/e2e/exam/result",
        *(f"pleura/e2e/net/{site}/stats" for site in sites if site != "recorder"),
        *(f"pleura/e2e/settings/{site}" for site in sites if site != "recorder"),
    }
    assert expected <= keys, sorted(expected - keys)
    # Replay it into another session and record that: the same keys come back.
    hub = f"tcp/127.0.0.1:{free_port()}"
    copy = tmp_path / "replayed.mcap"
    remapped = {k.replace("pleura/e2e/", "pleura/again/") for k in keys}
    alive = {k for k in remapped if "/alive/" in k}
    recorder = CliProcess(
        "record", "--session", "again", "--listen", hub, "-o", str(copy),
        cwd=tmp_path, stderr=subprocess.STDOUT,
    )  # fmt: skip
    try:
        recorder.wait_for_line("(ready)", 60.0)
        replay = subprocess.run(
            pleura(
                "replay",
                str(mcap),
                "--remap-session",
                "again",
                "--rate",
                "4",
                "--connect",
                hub,
                "--listen",
                "tcp/127.0.0.1:0",
                "--wait-matching",
                "10",
                # Into a recorder: lossless. With the live QoS a 4x burst may drop the
                # one anatomy model (bulk, DROP), and this test is about the keys.
                "--congestion",
                "block",
            ),
            capture_output=True,
            text=True,
            cwd=tmp_path,
            timeout=600,
        )
        assert replay.returncode == 0, replay.stdout + replay.stderr
        # every key in the copy, as the recorder closes its chunks
        assert wait_for(lambda: remapped - set(read_topics(copy)) <= alive, 30.0, 0.2)
    finally:
        recorder.stop(signal.SIGTERM)
    replayed = set(read_topics(copy))
    assert remapped - replayed <= {k for k in remapped if "/alive/" in k}, sorted(
        remapped - replayed
    )
