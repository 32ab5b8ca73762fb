"""One simulated ultrasound frame from a probe pose and the measured wrench: the pure core
that the ultrasound site runs at 25 Hz (no I/O, no clock; the image's noise is seeded)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.geometry import so3
from services.ultrasound.bmode import BModeRenderer
from services.ultrasound.echo_model import EchoModel
from services.ultrasound.ground_truth_scene import GroundTruthScene
from services.ultrasound.imaged_lines import ImagedLines, image_lines
from services.ultrasound.linear_array import LinearArray
from services.ultrasound.probe_contact import ContactModel, normal_force
from services.ultrasound.scan_geometry import cast_scan_lines
from services.ultrasound.validity import FrameValidity, ValidityRule, assess_frame


@dataclass(frozen=True)
class SimulatedFrame:
    image: np.ndarray
    """u1, rows = depth (top = face), columns = lateral along TCP x; all zero out of contact."""
    lines: ImagedLines
    validity: FrameValidity
    normal_force_n: float


class UltrasoundSimulator:
    def __init__(
        self,
        scene: GroundTruthScene,
        array: LinearArray | None = None,
        *,
        contact: ContactModel | None = None,
        echo: EchoModel | None = None,
        rule: ValidityRule | None = None,
        seed: int = 0,
    ) -> None:
        self.scene = scene
        self.array = array or LinearArray()
        self.contact = contact or ContactModel()
        self.echo = echo or EchoModel()
        self.rule = rule or ValidityRule()
        self.renderer = BModeRenderer(self.array, self.echo, seed)

    def frame(
        self,
        position: np.ndarray,
        orientation: tuple[float, float, float, float],
        wrench: np.ndarray | None = None,
    ) -> SimulatedFrame:
        """The frame of a probe at TCP `position` with `orientation` (w, x, y, z); `wrench`:
        the measured external wrench at the TCP, base frame (None: no force measured)."""
        rotation = so3.to_matrix_array(np.asarray(orientation, float) / np.linalg.norm(orientation))
        lines = cast_scan_lines(self.scene, self.array, position, rotation)
        force = 0.0 if wrench is None else normal_force(np.asarray(wrench), lines.axis)
        imaged = image_lines(lines, force, self.contact, self.echo)
        validity = assess_frame(imaged, self.array.depth_m, self.rule)
        return SimulatedFrame(self.renderer.render(imaged), imaged, validity, force)
