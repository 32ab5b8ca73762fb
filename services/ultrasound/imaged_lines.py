"""What each scan line shows, in image depth: the rest geometry after coupling and compression.

The step between the ground-truth geometry (`ScanLines`) and both consumers, the B-mode
renderer and the validity rule, so that the image and its validity figures cannot disagree.

Image depth is measured from the face. Where a gel gap separates face and skin, it comes
first (anechoic) and the tissue keeps its rest thickness. Where the face is pressed into the
rest skin (the follower's skin gives under the contact force), the soft tissue between face
and bone or pleura is compressed by that indentation, so the pleura comes closer by as much:
image depth of the pleura = its distance from the face in the rest geometry. A tilted face
therefore sees a tilted pleura. Compression is bounded at `MAX_STRAIN` of the chest wall.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.ultrasound.echo_model import EchoModel
from services.ultrasound.probe_contact import ContactModel
from services.ultrasound.scan_geometry import ScanLines

MAX_STRAIN = 0.5
NO_WALL_M = 1.0
"""Rest wall thickness used where a line meets neither bone nor pleura."""
MIN_WALL_M = 1e-4
"""Floor of the wall thickness (a rib at the skin itself)."""


@dataclass(frozen=True)
class ImagedLines:
    lateral_m: np.ndarray
    in_contact: bool
    coupled: np.ndarray
    """Lines that image (skin at the face or within the gel layer); all False out of contact."""
    gel_m: np.ndarray
    """Image depth of the skin (the gel layer above it is anechoic)."""
    wall_rest_m: np.ndarray
    """Rest thickness of the chest wall on the line (skin to first bone or pleura)."""
    scale: np.ndarray
    """Compressed over rest thickness of the chest wall (1: not pressed)."""
    rib_m: np.ndarray
    """Image depth of the first bone surface; inf: none."""
    pleura_m: np.ndarray
    """Image depth of the pleura (whether or not a rib shadows it); inf: none."""
    shadowed: np.ndarray
    """A rib lies above the pleura on this line (or there is bone and no pleura)."""
    pleura_echo: np.ndarray
    """Relative pleura echo (1 at normal incidence; 0 shadowed, absent or uncoupled)."""

    @property
    def indentation_m(self) -> float:
        """How far the face presses into the tissue, at most over the coupled lines."""
        squeezed = self.wall_rest_m * (1.0 - self.scale)
        return float(squeezed[self.coupled].max()) if self.coupled.any() else 0.0


def image_lines(
    lines: ScanLines,
    normal_force_n: float,
    contact: ContactModel | None = None,
    echo: EchoModel | None = None,
) -> ImagedLines:
    contact = contact or ContactModel()
    echo = echo or EchoModel()
    in_contact = contact.in_contact(lines, normal_force_n)
    coupled = contact.coupled(lines) & in_contact
    gap = np.where(coupled, lines.gap_m, 0.0)
    gel = np.clip(gap, 0.0, None)
    rib, pleura = lines.rib_depth_m, lines.pleura_depth_m
    wall = np.clip(np.minimum(rib, pleura), MIN_WALL_M, NO_WALL_M)
    scale = np.clip((wall + np.minimum(gap, 0.0)) / wall, 1.0 - MAX_STRAIN, 1.0)

    def image_depth(rest: np.ndarray) -> np.ndarray:
        # compressed within the wall, unchanged below it
        return gel + np.minimum(rest, wall) * scale + np.maximum(rest - wall, 0.0)

    shadowed = np.isfinite(rib) & ~(pleura < rib)
    visible = coupled & np.isfinite(pleura) & ~shadowed
    return ImagedLines(
        lateral_m=lines.lateral_m,
        in_contact=in_contact,
        coupled=coupled,
        gel_m=gel,
        wall_rest_m=wall,
        scale=scale,
        rib_m=image_depth(rib),
        pleura_m=image_depth(pleura),
        shadowed=shadowed,
        pleura_echo=np.where(visible, echo.specular(lines.pleura_incidence_rad), 0.0),
    )
