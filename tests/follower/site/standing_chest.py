"""A synthetic chest stood up in front of the robot, and a device that pushes onto a rib."""

from __future__ import annotations

import numpy as np

from schemas import AnatomyModel
from services.anatomy.synthetic.synthetic_anatomy import synthetic_model
from services.leader.device import DeviceReading

# The synthetic chest (x lateral, y to the head, z out of the body) stood up in front of the
# robot: out of the body = −x of the base, head = +z, the patient's left (+x) = −y.
R = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
T = np.array([1.20, 0.0, 0.40])


def standing_model() -> AnatomyModel:
    m = synthetic_model(model_id="standing-synthetic")
    fields = dict(m.__dict__)

    def move(p: np.ndarray) -> np.ndarray:
        return (p.astype(np.float64) @ R.T + T).astype(np.float32)

    fields["skin_vertices"] = move(m.skin_vertices)
    fields["skin_face_normals"] = (m.skin_face_normals @ R.T).astype(np.float32)
    fields["rib_direction"] = (m.rib_direction @ R.T).astype(np.float32)
    fields["tubes"] = [
        t.model_copy(update={"vertices": move(t.vertices), "centre_line": move(t.centre_line)})
        for t in m.tubes
    ]
    return AnatomyModel(**fields)


class PushOntoRib:
    """From the aligned pose: over the left 3rd rib in 2 s, then 4 cm into the chest."""

    name = "push"

    DURATION_S = 4.0

    def __init__(self, target: np.ndarray) -> None:
        self.target = target
        self.start: np.ndarray | None = None
        self.orientation = (1.0, 0.0, 0.0, 0.0)
        self.t0: int | None = None
        self.elapsed_s = 0.0
        """Time since the first reading: the push is complete from DURATION_S on."""

    def align(self, position, orientation) -> None:
        self.start, self.orientation = np.asarray(position, float), tuple(orientation)

    def read(self, t_ns: int) -> DeviceReading:
        self.t0 = self.t0 or t_ns
        t = self.elapsed_s = (t_ns - self.t0) * 1e-9
        assert self.start is not None
        above = self.target - np.array([0.08, 0.0, 0.0])
        if t < 2.0:
            p = self.start + min(t / 2.0, 1.0) * (above - self.start)
        else:
            p = above + min((t - 2.0) / 2.0, 1.0) * np.array([0.12, 0.0, 0.0])
        return DeviceReading(tuple(p.tolist()), self.orientation, engaged=True)

    def render(self, wrench, t_ns: int) -> None:
        return None

    def close(self) -> None:
        return None
