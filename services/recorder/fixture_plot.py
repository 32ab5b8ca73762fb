"""Reference vs constrained pose over time, like the paper's fixture-validation figure.

Pure: arrays in, a PNG path out (matplotlib, Agg backend, no display). The CLI
(`pleura plot fixtures FILE.mcap`) reads the recording and calls `plot_fixtures`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from services.geometry import so3


def plot_fixtures(
    t: np.ndarray,
    ref_position: np.ndarray,
    constrained_position: np.ndarray,
    ref_orientation: np.ndarray,
    constrained_orientation: np.ndarray,
    out_png: str | Path,
    *,
    position_active: np.ndarray | None = None,
    orientation_active: np.ndarray | None = None,
    title: str = "Virtual fixtures: reference vs constrained",
) -> Path:
    """Six panels (x, y, z in mm; rotation vector x, y, z in rad), reference dashed,
    constrained solid, spans where a position/orientation constraint was active shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(t, dtype=np.float64)
    t = t - t[0] if len(t) else t
    rp = np.asarray(ref_position, dtype=np.float64) * 1000.0
    cp = np.asarray(constrained_position, dtype=np.float64) * 1000.0
    rr = so3.log_path(np.asarray(ref_orientation))
    cr = so3.log_path(np.asarray(constrained_orientation))
    fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
    names = "xyz"
    for i in range(3):
        for col, (ref, con, unit, act) in enumerate(
            ((rp, cp, "mm", position_active), (rr, cr, "rad", orientation_active))
        ):
            ax = axes[i, col]
            if act is not None and len(t):
                ax.fill_between(
                    t, 0, 1, where=np.asarray(act, bool), transform=ax.get_xaxis_transform(),
                    color="salmon", alpha=0.25, lw=0,
                )  # fmt: skip
            ax.plot(t, ref[:, i], "--", color="0.4", lw=1.0, label="reference")
            ax.plot(t, con[:, i], "-", color="C0" if col == 0 else "C3", lw=1.2,
                    label="constrained")  # fmt: skip
            kind = "position" if col == 0 else "rotation vector"
            ax.set_ylabel(f"{kind} {names[i]} [{unit}]")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
