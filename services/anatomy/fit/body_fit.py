"""The staged body fit of the paper: translation, then pose, then shape, by AdamW on Chamfer.

Two modes share the stages' order:
- `fast` (default): a few dozen iterations per stage; nearest neighbours from KD-trees
  (skin vertices' tree rebuilt every `refresh_every` iterations, the scan's built once); only
  skin vertices facing a camera are pulled toward the scan (the back is never seen); a
  Geman–McClure robust penalty; the rigid stages move a precomputed skin instead of re-skinning;
  the shape stage also frees the translation, because Anny's phenotypes move the chest; a
  short final stage refines everything together at a small step.
- `baseline`: the authors' recipe (t 0.1/100 → R 0.03/100 → t+R 0.01/100 → pose 0.02/200 →
  shape 0.2/400 with 0.02‖β−β₀‖²), plain squared Chamfer over all vertices, neighbours by an
  exhaustive all-pairs search each iteration — for the benchmark's side-by-side comparison.
Each stage reports the symmetric Chamfer distance (mm) before and after it.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse
import torch
from scipy.spatial import cKDTree
from tqdm import tqdm

from services.anatomy.fit.body_model import BodyModel, BodyParameters
from services.anatomy.fit.chamfer import chamfer_mm, geman_mcclure, nearest_dense
from services.anatomy.ribs.skin_surface import face_normals

MAX_SCAN_POINTS = 8000
ROBUST_SCALE_M = 0.03
MODEL_TO_SCAN_CUTOFF_M = 0.08


@dataclass(frozen=True)
class StageSpec:
    name: str
    free: tuple[str, ...]
    lr: float
    iterations: int
    shape_regulariser: float = 0.0


FAST_STAGES: tuple[StageSpec, ...] = (
    StageSpec("translation", ("translation",), 0.02, 30),
    StageSpec("rotation", ("global_rotation",), 0.02, 30),
    StageSpec("translation+rotation", ("translation", "global_rotation"), 0.004, 30),
    StageSpec("pose", ("pose",), 0.02, 40),
    StageSpec("shape", ("shape", "translation"), 0.02, 100, 0.02),
    StageSpec("refine", ("pose", "shape", "translation", "global_rotation"), 0.003, 40, 0.02),
)
"""Shape 100 and refine 40 iterations: at 60/25 the shape stage had not converged (six
bench subjects: skin error 5.09 → 4.19 mm, rib centre lines 7.97 → 7.23 mm, for 6.1 → 7.3 s
median per fit)."""

BASELINE_STAGES: tuple[StageSpec, ...] = (
    StageSpec("translation", ("translation",), 0.1, 100),
    StageSpec("rotation", ("global_rotation",), 0.03, 100),
    StageSpec("translation+rotation", ("translation", "global_rotation"), 0.01, 100),
    StageSpec("pose", ("pose",), 0.02, 200),
    StageSpec("shape", ("shape",), 0.2, 400, 0.02),
)


@dataclass
class FitConfig:
    mode: str = "fast"
    stages: tuple[StageSpec, ...] | None = None
    iteration_scale: float = 1.0
    """Multiplies every stage's iteration count (tests use small fits)."""
    refresh_every: int = 5
    max_scan_points: int = MAX_SCAN_POINTS
    progress: bool = True
    seed: int = 0

    def resolved_stages(self) -> tuple[StageSpec, ...]:
        stages = self.stages or (BASELINE_STAGES if self.mode == "baseline" else FAST_STAGES)
        return tuple(
            StageSpec(
                s.name,
                s.free,
                s.lr,
                max(1, round(s.iterations * self.iteration_scale)),
                s.shape_regulariser,
            )
            for s in stages
        )


@dataclass
class StageReport:
    name: str
    iterations: int
    seconds: float
    loss_start: float
    loss_end: float
    chamfer_start_mm: float
    chamfer_end_mm: float


@dataclass
class BodyFitResult:
    parameters: BodyParameters
    vertices: np.ndarray
    joints: dict[str, np.ndarray]
    stages: list[StageReport] = field(default_factory=list)
    seconds: float = 0.0

    def report_lines(self) -> list[str]:
        return [
            f"{s.name:<22} {s.iterations:4d} it {s.seconds:6.2f} s  chamfer "
            f"{s.chamfer_start_mm:6.2f} → {s.chamfer_end_mm:6.2f} mm"
            for s in self.stages
        ]


@functools.lru_cache(maxsize=4)
def _incidence(faces_bytes: bytes, n_faces: int, n_vertices: int) -> scipy.sparse.csr_matrix:
    faces = np.frombuffer(faces_bytes, dtype=np.int32).reshape(n_faces, 3)
    rows = faces.ravel()
    cols = np.repeat(np.arange(n_faces), 3)
    return scipy.sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_vertices, n_faces))


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    faces = np.ascontiguousarray(faces, dtype=np.int32)
    incidence = _incidence(faces.tobytes(), len(faces), len(vertices))
    normals = incidence @ face_normals(vertices, faces)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def facing_cameras(
    vertices: np.ndarray, faces: np.ndarray, camera_centres: np.ndarray
) -> np.ndarray:
    """Vertices whose normal faces at least one camera: the ones a scan can show."""
    normals = _vertex_normals(vertices, faces)
    facing = np.zeros(len(vertices), bool)
    for centre in camera_centres:
        view = centre - vertices
        view /= np.linalg.norm(view, axis=1, keepdims=True)
        facing |= (normals * view).sum(1) > 0.1
    return facing


def initial_parameters(model: BodyModel, scan: np.ndarray) -> BodyParameters:
    """Canonical facing (patient toward the robot), bounding boxes' centres aligned."""
    params = model.default_parameters()
    with torch.no_grad():
        vertices = model.forward(params).vertices.double().numpy()
    lo, hi = np.percentile(scan, 1, axis=0), np.percentile(scan, 99, axis=0)
    shift = 0.5 * (lo + hi) - 0.5 * (vertices.min(0) + vertices.max(0))
    shift[2] = hi[2] - vertices[:, 2].max()  # heads aligned (feet are cut by the floor)
    params.translation = params.translation + torch.as_tensor(shift, dtype=params.translation.dtype)
    return params


class _Objective:
    """Chamfer between the scan and the skin with cached correspondences."""

    def __init__(self, model: BodyModel, scan: np.ndarray, cameras: np.ndarray, dense: bool):
        self.model = model
        self.scan_np = scan
        self.scan = torch.as_tensor(scan, dtype=torch.float32)
        self.scan_tree = cKDTree(scan)
        self.cameras = cameras
        self.dense = dense
        self.faces = model.faces
        self._scan_to_model: np.ndarray | None = None
        self._model_idx: np.ndarray | None = None
        self._model_to_scan: np.ndarray | None = None

    def refresh(self, vertices: np.ndarray) -> None:
        _, self._scan_to_model = cKDTree(vertices).query(self.scan_np)
        visible = np.flatnonzero(facing_cameras(vertices, self.faces, self.cameras))
        distance, nearest = self.scan_tree.query(vertices[visible])
        near = distance < MODEL_TO_SCAN_CUTOFF_M
        self._model_idx, self._model_to_scan = visible[near], nearest[near]

    def loss(self, vertices: torch.Tensor) -> torch.Tensor:
        vertices = vertices.to(torch.float32)
        if self.dense:
            to_model = nearest_dense(self.scan, vertices.detach())
            to_scan = nearest_dense(vertices.detach(), self.scan)
            d_scan = ((self.scan - vertices[to_model]) ** 2).sum(1)
            d_model = ((vertices - self.scan[to_scan]) ** 2).sum(1)
            return d_scan.mean() + d_model.mean()
        d_scan = ((self.scan - vertices[self._scan_to_model]) ** 2).sum(1)
        d_model = ((vertices[self._model_idx] - self.scan[self._model_to_scan]) ** 2).sum(1)
        return (
            geman_mcclure(d_scan, ROBUST_SCALE_M).mean()
            + geman_mcclure(d_model, ROBUST_SCALE_M).mean()
        ) / (ROBUST_SCALE_M**2)

    def chamfer(self, vertices: np.ndarray) -> float:
        """The reported Chamfer distance (mm): scan points to the skin, plus the skin vertices
        facing a camera that have scan data within the cut-off, back to the scan."""
        visible = facing_cameras(vertices, self.faces, self.cameras)
        distance, _ = self.scan_tree.query(vertices[visible])
        covered = np.flatnonzero(visible)[distance < MODEL_TO_SCAN_CUTOFF_M]
        mask = np.zeros(len(vertices), bool)
        mask[covered] = True
        return chamfer_mm(self.scan_np, vertices, mask)


def fit_body(
    model: BodyModel,
    scan_points: np.ndarray,
    camera_centres: np.ndarray,
    config: FitConfig | None = None,
    initial: BodyParameters | None = None,
) -> BodyFitResult:
    config = config or FitConfig()
    started = time.perf_counter()
    rng = np.random.default_rng(config.seed)
    scan = np.asarray(scan_points, dtype=np.float64)
    if len(scan) > config.max_scan_points and config.mode != "baseline":
        scan = scan[rng.choice(len(scan), config.max_scan_points, replace=False)]
    objective = _Objective(model, scan, np.asarray(camera_centres), config.mode == "baseline")
    params = (initial or initial_parameters(model, scan)).detached()
    reference_shape = params.shape.clone()
    stages = config.resolved_stages()
    reports = []
    bar = tqdm(
        total=sum(s.iterations for s in stages),
        disable=not config.progress,
        desc="fit",
        unit="it",
        leave=False,
    )
    for stage in stages:
        stage_start = time.perf_counter()
        rigid = set(stage.free) <= {"translation", "global_rotation"}
        with torch.no_grad():
            fixed_skin = model.canonical_vertices(params) if rigid else None
            start_vertices = model.forward(params).vertices.double().numpy()
        chamfer_start = objective.chamfer(start_vertices)
        tensors = {
            name: getattr(params, name).clone().requires_grad_(name in stage.free)
            for name in ("translation", "global_rotation", "pose", "shape")
        }
        trial = BodyParameters(**tensors)
        groups = [
            {"params": [tensors[n]], "weight_decay": 1e-2 if n == "pose" else 0.0}
            for n in stage.free
        ]
        optimiser = torch.optim.AdamW(groups, lr=stage.lr)
        loss_start = loss_value = float("nan")
        vertices_np = start_vertices
        for iteration in range(stage.iterations):
            if not objective.dense and iteration % config.refresh_every == 0:
                objective.refresh(vertices_np)
            optimiser.zero_grad()
            if rigid:
                vertices = model.place(fixed_skin, trial)
            else:
                vertices = model.forward(trial).vertices
            loss = objective.loss(vertices)
            if stage.shape_regulariser and "shape" in stage.free:
                loss = (
                    loss
                    + stage.shape_regulariser * ((tensors["shape"] - reference_shape) ** 2).sum()
                )
            loss.backward()
            optimiser.step()
            with torch.no_grad():
                tensors["shape"].clamp_(0.0, 1.0)
            vertices_np = vertices.detach().double().numpy()
            loss_value = float(loss.detach())
            if iteration == 0:
                loss_start = loss_value
            bar.set_description(f"fit {stage.name}")
            bar.set_postfix(loss=f"{loss_value:.4g}")
            bar.update(1)
        params = trial.detached()
        with torch.no_grad():
            end_vertices = model.forward(params).vertices.double().numpy()
        reports.append(
            StageReport(
                stage.name,
                stage.iterations,
                time.perf_counter() - stage_start,
                loss_start,
                loss_value,
                chamfer_start,
                objective.chamfer(end_vertices),
            )
        )
    bar.close()
    with torch.no_grad():
        out = model.forward(params)
    return BodyFitResult(
        parameters=params,
        vertices=out.vertices.double().numpy(),
        joints={k: v.double().numpy() for k, v in out.joints.items()},
        stages=reports,
        seconds=time.perf_counter() - started,
    )
