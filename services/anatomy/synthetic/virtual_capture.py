"""Two virtual RGB-D cameras on tripods looking at the subject, with realistic trouble.

open3d ray casting of the subject's skin in a room (floor, wall, a cabinet, a drip stand, the
robot's pedestal). Depth noise is Gaussian along each ray with σ = 1 % of the range (about a
ZED 2's); the reported extrinsics (camera-to-base) carry a robot-registration error shared by
both cameras (5 mm, 0.3°) and a larger error of the second camera relative to the first
(2 cm, 1°), which the ICP merge must remove. Camera frame: OpenCV (x right, y down, z forward).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from schemas.fit_request import Capture
from services.anatomy.capture.patient_placement import (
    CAMERA_AZIMUTH_DEG,
    CAMERA_DISTANCE_M,
    CAMERA_HEIGHT_ABOVE_FLOOR_M,
    FLOOR_Z_M,
    WALL_X_M,
)
from services.geometry.so3_torch import exp_array

WIDTH, HEIGHT = 640, 480
FOCAL_PX = 420.0
DEPTH_NOISE_FRACTION = 0.01
ROBOT_CALIBRATION_ERROR = (0.005, 0.3)
"""(metres, degrees) shared camera-to-robot error."""
INTER_CAMERA_ERROR = (0.02, 1.0)
"""(metres, degrees) extra error of camera 2 relative to camera 1."""
PERSON_LABEL = 0


@dataclass
class VirtualCaptureResult:
    captures: list[Capture]
    person_masks: list[np.ndarray]
    """Per camera, (H, W) True where the pixel sees the subject (ground truth for tests)."""
    true_extrinsics: list[np.ndarray]


def _tensor_mesh(mesh: o3d.geometry.TriangleMesh) -> o3d.t.geometry.TriangleMesh:
    return o3d.t.geometry.TriangleMesh.from_legacy(mesh)


def _box(size: tuple[float, float, float], centre: tuple[float, float, float]):
    box = o3d.geometry.TriangleMesh.create_box(*size)
    box.translate(np.array(centre) - 0.5 * np.array(size))
    return box


def _cylinder(radius: float, height: float, base: tuple[float, float, float]):
    cyl = o3d.geometry.TriangleMesh.create_cylinder(radius, height, resolution=24)
    cyl.translate(np.array(base) + np.array([0, 0, height / 2]))
    return cyl


def room_meshes() -> list[tuple[str, o3d.geometry.TriangleMesh, tuple[int, int, int]]]:
    """Background objects (name, mesh, colour): floor, wall, cabinet, drip stand, robot."""
    return [
        ("floor", _box((6.0, 6.0, 0.02), (0.5, 0.0, FLOOR_Z_M - 0.01)), (150, 140, 130)),
        ("wall", _box((0.05, 6.0, 3.0), (WALL_X_M + 0.025, 0.0, FLOOR_Z_M + 1.5)), (215, 215, 205)),
        ("cabinet", _box((0.5, 0.45, 0.9), (1.05, 1.25, FLOOR_Z_M + 0.45)), (90, 110, 160)),
        ("drip_stand", _cylinder(0.015, 1.8, (0.95, -1.15, FLOOR_Z_M)), (180, 180, 185)),
        ("robot_pedestal", _cylinder(0.18, 1.0, (0.0, 0.0, FLOOR_Z_M)), (60, 60, 60)),
        ("robot_link", _cylinder(0.07, 0.45, (0.0, 0.0, 0.0)), (240, 120, 30)),
    ]


def look_at_extrinsics(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Camera-to-base 4×4 of an OpenCV camera at `eye` looking at `target`, image up ≈ +z."""
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.array([0.0, 0.0, 1.0]))
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([right, down, forward], axis=1)
    pose[:3, 3] = eye
    return pose


def tripod_extrinsics(chest_centre: np.ndarray) -> list[np.ndarray]:
    """Two tripods in front of the patient, left and right of the robot."""
    poses = []
    for sign in (1.0, -1.0):
        az = np.radians(CAMERA_AZIMUTH_DEG) * sign
        eye = chest_centre + CAMERA_DISTANCE_M * np.array([-np.cos(az), np.sin(az), 0.0])
        eye[2] = FLOOR_Z_M + CAMERA_HEIGHT_ABOVE_FLOOR_M
        poses.append(look_at_extrinsics(eye, chest_centre + np.array([0.0, 0.0, -0.15])))
    return poses


def intrinsics_matrix() -> np.ndarray:
    return np.array([[FOCAL_PX, 0, WIDTH / 2 - 0.5], [0, FOCAL_PX, HEIGHT / 2 - 0.5], [0, 0, 1]])


def perturbation(rng: np.random.Generator, translation_m: float, rotation_deg: float) -> np.ndarray:
    """A rigid error of exactly these magnitudes in random directions."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    error = np.eye(4)
    error[:3, :3] = exp_array(axis * np.radians(rotation_deg))
    error[:3, 3] = direction * translation_m
    return error


def render_rgbd(
    scene: o3d.t.geometry.RaycastingScene,
    colours: dict[int, np.ndarray],
    extrinsics: np.ndarray,
    rng: np.random.Generator,
    noise_fraction: float = DEPTH_NOISE_FRACTION,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Colour (H, W, 3) u1, z-depth (H, W) f4 with NaN holes, geometry id per pixel."""
    k = intrinsics_matrix()
    u, v = np.meshgrid(np.arange(WIDTH), np.arange(HEIGHT))
    rays_cam = np.stack(
        [(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], np.ones_like(u, dtype=float)], -1
    )
    rays_cam /= np.linalg.norm(rays_cam, axis=-1, keepdims=True)
    dirs = rays_cam.reshape(-1, 3) @ extrinsics[:3, :3].T
    origins = np.broadcast_to(extrinsics[:3, 3], dirs.shape)
    answer = scene.cast_rays(o3d.core.Tensor(np.concatenate([origins, dirs], 1).astype(np.float32)))
    t_hit = answer["t_hit"].numpy().astype(np.float64)
    geometry = answer["geometry_ids"].numpy().astype(np.int64)
    normals = answer["primitive_normals"].numpy()
    hit = np.isfinite(t_hit)
    geometry[~hit] = -1
    noisy = t_hit + rng.normal(0.0, 1.0, t_hit.shape) * noise_fraction * np.where(hit, t_hit, 0)
    depth = (noisy * rays_cam.reshape(-1, 3)[:, 2]).astype(np.float32)
    depth[~hit] = np.nan
    shade = np.clip(np.abs((normals * dirs).sum(1)), 0.2, 1.0)
    colour = np.zeros((len(t_hit), 3))
    for gid, rgb in colours.items():
        sel = geometry == gid
        colour[sel] = rgb[None] * shade[sel, None]
    colour += rng.normal(0.0, 3.0, colour.shape)
    colour = np.clip(colour, 0, 255).astype(np.uint8)
    return (
        colour.reshape(HEIGHT, WIDTH, 3),
        depth.reshape(HEIGHT, WIDTH),
        geometry.reshape(HEIGHT, WIDTH),
    )


def capture_subject(
    skin_vertices: np.ndarray,
    skin_faces: np.ndarray,
    seed: int,
    noise_fraction: float = DEPTH_NOISE_FRACTION,
    robot_error: tuple[float, float] = ROBOT_CALIBRATION_ERROR,
    inter_camera_error: tuple[float, float] = INTER_CAMERA_ERROR,
    with_clutter: bool = True,
) -> VirtualCaptureResult:
    """Two RGB-D captures of the skin (robot base frame) with noise and calibration error."""
    rng = np.random.default_rng(seed)
    scene = o3d.t.geometry.RaycastingScene()
    person = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.asarray(skin_vertices, float)),
        o3d.utility.Vector3iVector(np.asarray(skin_faces, np.int32)),
    )
    colours = {scene.add_triangles(_tensor_mesh(person)): np.array([224.0, 172.0, 150.0])}
    assert PERSON_LABEL in colours
    if with_clutter:
        for _, mesh, rgb in room_meshes():
            colours[scene.add_triangles(_tensor_mesh(mesh))] = np.array(rgb, float)
    chest = np.asarray(skin_vertices).mean(axis=0)
    chest[2] = np.percentile(np.asarray(skin_vertices)[:, 2], 75)
    true_poses = tripod_extrinsics(chest)
    shared = perturbation(rng, *robot_error)
    pair = perturbation(rng, *inter_camera_error)
    captures, masks = [], []
    for i, pose in enumerate(true_poses):
        colour, depth, gid = render_rgbd(scene, colours, pose, rng, noise_fraction)
        reported = shared @ pose if i == 0 else shared @ pair @ pose
        captures.append(
            Capture(
                camera_id=f"tripod{i}",
                colour=colour,
                depth_m=depth,
                intrinsics=intrinsics_matrix().ravel().tolist(),
                extrinsics=reported.ravel().tolist(),
            )
        )
        masks.append(gid == PERSON_LABEL)
    return VirtualCaptureResult(captures, masks, true_poses)
