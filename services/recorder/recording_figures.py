"""The two figures drawn from a recording: reference vs constrained pose, and the probe path.

`pleura plot`, the demo's report and the study's report all draw them through here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from services.anatomy.synthetic.subject_folder import ground_truth_folder
from services.recorder.fixture_plot import plot_fixtures
from services.recorder.fixture_series import read_fixture_series
from services.recorder.probe_path_plot import plot_probe_path
from services.recorder.probe_path_series import read_probe_path


def draw_fixtures_figure(mcap: Path, out: Path, session: str | None = None) -> str:
    """Reference vs constrained pose over time; returns a line saying what was drawn."""
    series = read_fixture_series(mcap, session)
    plot_fixtures(
        series.t_s,
        series.reference_position,
        series.constrained_position,
        series.reference_orientation,
        series.constrained_orientation,
        out,
        position_active=series.position_active,
        orientation_active=series.orientation_active,
    )
    return f"wrote {out} ({len(series.t_s)} samples, {series.t_s[-1]:.1f} s)"


def true_rib_lines(subject: Path) -> list[np.ndarray]:
    """The ground-truth rib centre lines on the skin of an `anatomy synth` folder."""
    with np.load(ground_truth_folder(subject) / "anatomy.npz") as data:
        return [data[k] for k in data.files if k.startswith("skin_rib_")]


def draw_probe_path_figure(
    mcap: Path, out: Path, subject: Path | None = None, session: str | None = None
) -> str:
    """The probe's path over the fitted ribs (and the true ones, given the subject's folder);
    returns a line saying what was drawn."""
    series = read_probe_path(mcap, session)
    plot_probe_path(
        series.tcp_position,
        series.in_contact,
        out,
        rib_centre_lines=series.rib_centre_lines,
        true_rib_centre_lines=true_rib_lines(Path(subject)) if subject is not None else [],
        exam_points=series.exam_points,
        vf_active=series.vf_active,
    )
    return f"wrote {out} ({len(series.t_s)} poses, {int(series.in_contact.sum())} in contact)"
