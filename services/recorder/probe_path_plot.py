"""The probe's path over the ribs, seen from the front: the paper's path figure.

The patient faces the robot (−x), so the frontal plane is (y, z) of the robot base frame.
Rib tubes' centre lines (the fitted model) in salmon, the exam points as crosses, the TCP
path coloured by contact, VF activity marked. Pure: arrays in, PNG out.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

SALMON = "#fa8072"


def plot_probe_path(
    tcp_position: np.ndarray,
    in_contact: np.ndarray,
    out_png: str | Path,
    *,
    rib_centre_lines: Sequence[np.ndarray] = (),
    true_rib_centre_lines: Sequence[np.ndarray] = (),
    exam_points: dict[str, np.ndarray] | None = None,
    vf_active: np.ndarray | None = None,
    title: str = "Probe path over the ribs (front view)",
) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = np.asarray(tcp_position, float) * 1000.0
    contact = np.asarray(in_contact, bool)
    fig, ax = plt.subplots(figsize=(7, 7))
    for i, line in enumerate(true_rib_centre_lines):
        line = np.asarray(line) * 1000.0
        ax.plot(
            -line[:, 1],
            line[:, 2],
            color="0.6",
            lw=1,
            ls=":",
            label="ribs (ground truth)" if i == 0 else None,
        )
    for i, line in enumerate(rib_centre_lines):
        line = np.asarray(line) * 1000.0
        ax.plot(
            -line[:, 1],
            line[:, 2],
            color=SALMON,
            lw=5,
            alpha=0.7,
            solid_capstyle="round",
            label="rib tubes (fitted model)" if i == 0 else None,
        )
    if len(p):
        ax.plot(-p[:, 1], p[:, 2], color="0.75", lw=0.8, label="probe (free)")
        touching = np.where(contact, p[:, 2], np.nan)
        ax.plot(-p[:, 1], touching, color="tab:blue", lw=1.6, label="probe (in contact)")
        if vf_active is not None and np.any(vf_active):
            active = np.asarray(vf_active, bool)
            ax.scatter(
                -p[active, 1],
                p[active, 2],
                s=2,
                color="tab:red",
                zorder=3,
                label="rib fixture active",
            )
    for name, point in (exam_points or {}).items():
        point = np.asarray(point) * 1000.0
        ax.plot(-point[1], point[2], "k+", ms=14, mew=2)
        ax.annotate(
            name, (-point[1], point[2]), textcoords="offset points", xytext=(6, 6), fontsize=8
        )
    ax.set_xlabel("−y (mm): patient's right ← → patient's left")
    ax.set_ylabel("z (mm, up)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(out_png)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
