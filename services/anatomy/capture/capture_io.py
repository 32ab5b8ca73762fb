"""Captures on disk, in a format real cameras can write too.

A capture folder holds `captures.json` and, per camera, a colour PNG (8-bit RGB), a depth PNG
(16-bit, millimetres, 0 = no depth; `depth_scale_m` says the unit) or a `.npy` float32 depth
in metres, or a PLY point cloud in the camera frame; the JSON gives each camera's 3×3
intrinsics and 4×4 camera-to-base extrinsics (row-major) in the robot base frame:

    {"frame_id": "robot_base", "units": "m",
     "cameras": [{"camera_id": "tripod0", "colour": "tripod0_colour.png",
                  "depth": "tripod0_depth.png", "depth_scale_m": 0.001,
                  "intrinsics": [...9], "extrinsics": [...16]}]}
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import open3d as o3d

from schemas.fit_request import Capture

MANIFEST = "captures.json"
DEPTH_SCALE_M = 0.001


def save_captures(folder: Path, captures: list[Capture], depth_format: str = "png") -> Path:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    cameras = []
    for capture in captures:
        entry: dict[str, object] = {
            "camera_id": capture.camera_id,
            "intrinsics": list(capture.intrinsics),
            "extrinsics": list(capture.extrinsics),
        }
        if capture.colour is not None:
            name = f"{capture.camera_id}_colour.png"
            o3d.io.write_image(
                str(folder / name), o3d.geometry.Image(np.ascontiguousarray(capture.colour))
            )
            entry["colour"] = name
        if capture.depth_m is not None:
            depth = np.asarray(capture.depth_m, dtype=np.float32)
            if depth_format == "npy":
                name = f"{capture.camera_id}_depth.npy"
                np.save(folder / name, depth)
            else:
                name = f"{capture.camera_id}_depth.png"
                mm = np.where(np.isfinite(depth), np.round(depth / DEPTH_SCALE_M), 0)
                mm = np.clip(mm, 0, 65535).astype(np.uint16)
                o3d.io.write_image(str(folder / name), o3d.geometry.Image(mm))
                entry["depth_scale_m"] = DEPTH_SCALE_M
            entry["depth"] = name
        if capture.points is not None:
            name = f"{capture.camera_id}_points.ply"
            cloud = o3d.geometry.PointCloud(
                o3d.utility.Vector3dVector(np.asarray(capture.points, float))
            )
            o3d.io.write_point_cloud(str(folder / name), cloud)
            entry["points"] = name
        cameras.append(entry)
    manifest = {"frame_id": "robot_base", "units": "m", "cameras": cameras}
    (folder / MANIFEST).write_text(json.dumps(manifest, indent=2))
    return folder


def load_captures(folder: Path) -> list[Capture]:
    folder = Path(folder)
    manifest = json.loads((folder / MANIFEST).read_text())
    if manifest.get("units", "m") != "m":
        raise ValueError("captures must be in metres")
    captures = []
    for entry in manifest["cameras"]:
        colour = depth = points = None
        if "colour" in entry:
            colour = np.asarray(o3d.io.read_image(str(folder / entry["colour"])))[..., :3]
        if "depth" in entry:
            path = folder / entry["depth"]
            if path.suffix == ".npy":
                depth = np.load(path).astype(np.float32)
            else:
                raw = np.asarray(o3d.io.read_image(str(path))).astype(np.float32)
                depth = np.where(
                    raw > 0, raw * float(entry.get("depth_scale_m", DEPTH_SCALE_M)), np.nan
                )
                depth = depth.astype(np.float32)
        if "points" in entry:
            points = np.asarray(o3d.io.read_point_cloud(str(folder / entry["points"])).points)
            points = points.astype(np.float32)
        captures.append(
            Capture(
                camera_id=entry["camera_id"],
                colour=colour,
                depth_m=depth,
                points=points,
                intrinsics=entry["intrinsics"],
                extrinsics=entry["extrinsics"],
            )
        )
    return captures
