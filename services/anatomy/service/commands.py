"""Offline commands behind `pleura anatomy synth / fit / show` (the CLI parses, these act)."""

from __future__ import annotations

import json
import zlib
from dataclasses import replace
from pathlib import Path

import numpy as np

from schemas.anatomy_model import AnatomyModel
from services.anatomy.capture.capture_io import MANIFEST, load_captures, save_captures
from services.anatomy.fit.anny_body_model import load_anny_body_model
from services.anatomy.fit.body_fit import FitConfig
from services.anatomy.fit.fit_pipeline import fit_anatomy
from services.anatomy.service.model_io import load_model, save_model
from services.anatomy.synthetic.default_patient import DEFAULT_SEED, DEFAULT_SUBJECT_ID
from services.anatomy.synthetic.synthetic_subject import (
    realise_subject,
    sample_subject_spec,
    write_subject,
)
from services.anatomy.synthetic.virtual_capture import capture_subject


def synth(
    subject: str = DEFAULT_SUBJECT_ID,
    seed: int | None = None,
    out_dir: Path = Path("."),
    closer_m: float = 0.0,
) -> Path:
    """Sample a ground-truth subject, write its meshes (out_dir/ground_truth) and two virtual
    RGB-D captures (out_dir/captures). The default subject uses the embedded seed.
    `closer_m`: stand the subject that much closer to the robot than its spec draws it (a
    set-up step, so that the robot reaches its exam points); the rest of the draw is kept."""
    if seed is None:
        seed = (
            DEFAULT_SEED if subject == DEFAULT_SUBJECT_ID else zlib.crc32(subject.encode()) % 10_000
        )
    out_dir = Path(out_dir)
    model = load_anny_body_model()
    spec = sample_subject_spec(model, subject, seed)
    if closer_m:
        spec = replace(spec, chest_x_m=spec.chest_x_m - float(closer_m))
    truth = realise_subject(model, spec)
    write_subject(truth, out_dir)
    result = capture_subject(truth.skin_vertices, truth.skin_faces, seed)
    save_captures(out_dir / "captures", result.captures)
    (out_dir / "captures" / "subject.txt").write_text(subject + "\n")
    return out_dir


def capture_folder(input_dir: Path) -> Path:
    input_dir = Path(input_dir)
    if (input_dir / MANIFEST).exists():
        return input_dir
    if (input_dir / "captures" / MANIFEST).exists():
        return input_dir / "captures"
    raise FileNotFoundError(f"no {MANIFEST} in {input_dir} or {input_dir / 'captures'}")


def fit(
    input_dir: Path,
    out_path: Path,
    subject_id: str | None = None,
    mode: str = "fast",
    progress: bool = True,
    iteration_scale: float = 1.0,
) -> AnatomyModel:
    """Fit the captures in input_dir (or input_dir/captures) and save the model as .npz."""
    folder = capture_folder(input_dir)
    if subject_id is None:
        tag = folder / "subject.txt"
        subject_id = tag.read_text().strip() if tag.exists() else folder.parent.name
    outcome = fit_anatomy(
        load_captures(folder),
        subject_id,
        config=FitConfig(mode=mode, progress=progress, iteration_scale=iteration_scale),
    )
    save_model(outcome.model, Path(out_path))
    if progress:
        for line in outcome.body_fit.report_lines():
            print(line)
        print(json.dumps({k: round(v, 4) for k, v in outcome.model.timings_s.items()}))
    return outcome.model


def show(model_path: Path, png_path: Path) -> Path:
    """Render skin, rib tubes, centre lines and exam points to a PNG (matplotlib Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    model = load_model(Path(model_path))
    vertices = np.asarray(model.skin_vertices, float)
    faces = np.asarray(model.skin_faces)
    centre = np.mean([p.position for p in model.exam_points], axis=0)
    near = np.linalg.norm(vertices[faces].mean(1) - centre, axis=1) < 0.35
    fig = plt.figure(figsize=(12, 6))
    for i, (elev, azim) in enumerate(((10, 180), (25, 220))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        ax.plot_trisurf(
            *vertices.T, triangles=faces[near], color=(0.9, 0.75, 0.65), alpha=0.35, linewidth=0
        )
        for tube in model.tubes:
            tv = np.asarray(tube.vertices)
            ax.plot_trisurf(
                *tv.T, triangles=np.asarray(tube.faces), color="tab:blue", alpha=0.6, linewidth=0
            )
            ax.plot(*np.asarray(tube.centre_line).T, color="navy", linewidth=1)
        points = np.array([p.position for p in model.exam_points])
        ax.scatter(*points.T, color="red", s=40, depthshade=False)
        for p in model.exam_points:
            ax.text(*p.position, p.name, fontsize=7)
        lo, hi = centre - 0.3, centre + 0.3
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
    fig.suptitle(f"{model.subject_id} · model {model.model_id} · frame {model.frame_id}")
    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
    return png_path
