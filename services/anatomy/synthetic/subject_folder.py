"""Where a synthetic subject's ground truth lies on disk (what `pleura anatomy synth` writes).

A subject folder holds captures/ (what the fit sees) and ground_truth/ (what only the
simulation sees: skin and rib meshes, anatomy.npz). Tools take either the subject folder or
its ground_truth folder itself.
"""

from __future__ import annotations

from pathlib import Path

GROUND_TRUTH = "ground_truth"


def ground_truth_folder(path: Path) -> Path:
    """PATH/ground_truth when it exists, else PATH."""
    path = Path(path)
    return path / GROUND_TRUTH if (path / GROUND_TRUTH).is_dir() else path
