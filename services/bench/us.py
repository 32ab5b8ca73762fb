"""`pleura bench us`: simulated ultrasound frame synthesis, and whether the follower feels it.

1. Frame synthesis in-process (`UltrasoundSimulator.frame`: scan lines cast on the ground
   truth, B-mode image, validity), p50/p99 ms over many probe poses in contact around the four
   exam points of the default patient (`runs/subjects/default`; the flat ribbed phantom when
   that is missing). Target p99 ≤ 20 ms.
2. The live 1 kHz follower of `pleura bench follower` (wall clock, a leader process pressing
   the probe into the analytic chest over Zenoh) for `seconds`, first alone, then with the
   ultrasound site running in its own process at 25 Hz, nice 10, imaging the same chest (with
   phantom ribs under it, intercostal spaces at the pressing points). Reported: the follower's
   deadline misses both times (target ≤ 0.1 % with the ultrasound running) and what the
   ultrasound process did (frames, in-contact and valid frames, its synthesis time live).
Last line: JSON with frame_ms_p50, frame_ms_p99, follower_miss_pct_with_us.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import time
from pathlib import Path

import numpy as np

from services.geometry import so3
from services.ultrasound.ground_truth_scene import GroundTruthScene, scene_from_ribs
from services.ultrasound.simulator import UltrasoundSimulator

DEFAULT_SUBJECT = Path("runs") / "subjects" / "default"
EXAM_POINTS = ("right_ics2_mcl", "right_ics4_mcl", "left_ics2_mcl", "left_ics4_mcl")


def _orientation(z: np.ndarray, x_hint: np.ndarray, roll: float, tilt: np.ndarray) -> so3.Quat:
    """TCP orientation with z near `z` (tilted by the small rotation vector `tilt` in the tool
    frame), x near `x_hint` turned by `roll` about z."""
    turn = so3.compose(so3.exp((0.0, 0.0, roll)), so3.exp(tilt))
    return so3.compose(so3.frame(z, x_hint), turn)


def synthesis_scene() -> tuple[GroundTruthScene, list[tuple[np.ndarray, np.ndarray]], str]:
    """The scene to time, and (point on the skin, inward normal) centres for the poses."""
    if (DEFAULT_SUBJECT / "ground_truth" / "anatomy.npz").is_file():
        from services.ultrasound.ground_truth_io import load_ground_truth

        scene = load_ground_truth(DEFAULT_SUBJECT)
        with np.load(DEFAULT_SUBJECT / "ground_truth" / "anatomy.npz") as data:
            centres = [
                (data[f"exam_{n}_position"], data[f"exam_{n}_inward_normal"]) for n in EXAM_POINTS
            ]
        return scene, centres, f"default patient ({DEFAULT_SUBJECT})"
    from services.ultrasound.phantom import flat_phantom

    ph = flat_phantom()
    scene = scene_from_ribs(ph.skin, ph.ribs, ph.curves, name="phantom")
    inward = np.array([1.0, 0.0, 0.0])
    centres = [(np.array([0.95, y, z]), inward) for y in (-0.05, 0.05) for z in (0.37, 0.43)]
    return scene, centres, "flat ribbed phantom (no default patient)"


def measure_synthesis(n: int = 600, seed: int = 0) -> dict:
    """Frame synthesis time over `n` poses in contact: within 3 cm of the exam points, the
    face 0–4 mm into the skin, tilted up to 15°, any roll, 0–6 N."""
    import gc

    scene, centres, label = synthesis_scene()
    simulator = UltrasoundSimulator(scene, seed=seed)
    rng = np.random.default_rng(seed)
    poses = []
    for k in range(n):
        point, inward = centres[k % len(centres)]
        inward = inward / np.linalg.norm(inward)
        hint = np.array([0.0, 1.0, 0.0])
        offset = rng.uniform(-0.03, 0.03, 3)
        offset -= (offset @ inward) * inward
        orientation = _orientation(
            inward, hint, rng.uniform(-math.pi, math.pi), rng.normal(0, math.radians(7), 3)
        )
        z = np.array(so3.z_axis(orientation))
        skin, _, _ = scene.cast((point + offset - 0.05 * z)[None, :], z)
        if not np.isfinite(skin.t[0]):
            continue
        face = point + offset - 0.05 * z + (skin.t[0] + rng.uniform(0.0, 0.004)) * z
        force = rng.uniform(0.0, 6.0)
        poses.append((face, orientation, np.r_[-force * z, 0.0, 0.0, 0.0]))
    for p, q, w in poses[:20]:  # warm-up
        simulator.frame(p, q, w)
    samples, contact, valid = [], 0, 0
    gc.collect()
    for p, q, w in poses:
        start = time.perf_counter_ns()
        frame = simulator.frame(p, q, w)
        samples.append(time.perf_counter_ns() - start)
        contact += frame.validity.in_contact
        valid += frame.validity.valid
    ms = np.asarray(samples, float) / 1e6
    return {
        "scene": label,
        "poses": len(poses),
        "frame_ms_p50": float(np.percentile(ms, 50)),
        "frame_ms_p99": float(np.percentile(ms, 99)),
        "frame_ms_max": float(ms.max()),
        "in_contact_pct": 100.0 * contact / len(poses),
        "valid_pct": 100.0 * valid / len(poses),
        "image_shape": list(frame.image.shape),
    }


def chest_phantom_scene() -> GroundTruthScene:
    """The analytic chest the bench's follower presses on, with horizontal phantom ribs under
    it, 30 mm apart, so that intercostal spaces lie at the pressing points (patch y = 0 and
    ±60 mm)."""
    from services.follower.simulation.patient_surface import default_chest_surface
    from services.ultrasound.phantom import ribbed_phantom

    chest = default_chest_surface()

    def surface(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u, v = np.asarray(u, float), np.asarray(v, float)
        flat_u, flat_v = u.ravel(), v.ravel()
        points = np.array([chest.surface_point(a, b) for a, b in zip(flat_u, flat_v, strict=True)])
        normals = np.array(
            [chest.surface_normal(a, b) for a, b in zip(flat_u, flat_v, strict=True)]
        )
        return points.reshape(*u.shape, 3), -normals.reshape(*u.shape, 3)

    rib_v = [0.015 + 0.03 * k for k in range(-4, 4)]
    ph = ribbed_phantom(surface, (-0.12, 0.12), (-0.16, 0.16), rib_v, tissue_m=0.015)
    return scene_from_ribs(ph.skin, ph.ribs, ph.curves, name="analytic chest phantom")


def _ultrasound_process(port: int, seconds: float, results) -> None:
    import os

    from services.bench.follower import SESSION
    from services.site.site import Site
    from services.site.zenoh_config import TransportOptions
    from services.ultrasound.site import UltrasoundSite

    os.nice(10)  # as `pleura us` does
    simulator = UltrasoundSimulator(chest_phantom_scene())
    options = TransportOptions(connect=[f"tcp/127.0.0.1:{port}"], listen=["tcp/127.0.0.1:0"])
    with Site("ultrasound", SESSION, options, stats_period_s=0) as site:
        us = UltrasoundSite(site, simulator)
        results.put("ready")
        us.run(seconds)
        p50, p99 = us.synthesis_ms()
        results.put(
            {
                "frames": us.published,
                "in_contact": us.in_contact,
                "valid": us.valid,
                "acquisitions": us.hold.acquisitions,
                "live_frame_ms_p50": p50,
                "live_frame_ms_p99": p99,
                "loop_miss_pct": us.loop.statistics().miss_pct,
            }
        )


def run_live_with_ultrasound(seconds: float) -> tuple[dict, dict]:
    from services.bench.follower import run_live
    from services.site.zenoh_config import free_loopback_port

    port = free_loopback_port()
    ctx = mp.get_context("spawn")
    results = ctx.Queue()
    # Up before the follower and the leader, retrying its connection until the hub listens.
    process = ctx.Process(target=_ultrasound_process, args=(port, seconds + 8.0, results))
    process.start()
    try:
        if results.get(timeout=120) != "ready":
            raise RuntimeError("the ultrasound process did not start")
        live = run_live(seconds, port=port)
        us = results.get(timeout=60)
    finally:
        process.join(20)
        if process.is_alive():
            process.terminate()
    return live, us


def run(seconds: float = 30.0) -> dict:
    from services.bench.follower import run_live
    from services.site.zenoh_config import free_loopback_port

    synthesis = measure_synthesis()
    print(
        f"frame synthesis on the {synthesis['scene']}, {synthesis['poses']} poses "
        f"(image {synthesis['image_shape'][0]}×{synthesis['image_shape'][1]}, "
        f"{synthesis['in_contact_pct']:.0f} % in contact, {synthesis['valid_pct']:.0f} % valid): "
        f"p50 {synthesis['frame_ms_p50']:.2f} ms, p99 {synthesis['frame_ms_p99']:.2f} ms, "
        f"max {synthesis['frame_ms_max']:.2f} ms",
        flush=True,
    )
    alone = run_live(seconds, port=free_loopback_port())
    print(
        f"follower alone, {seconds:.0f} s at 1 kHz with a leader pressing: deadline misses "
        f"{alone['deadline_miss_pct']:.3f} % (lateness p99 {alone['lateness_us_p99']:.0f} µs)",
        flush=True,
    )
    live, us = run_live_with_ultrasound(seconds)
    print(
        f"follower with the ultrasound process: deadline misses {live['deadline_miss_pct']:.3f} % "
        f"(lateness p99 {live['lateness_us_p99']:.0f} µs); ultrasound {us['frames']} frames "
        f"({us['in_contact']} in contact, {us['valid']} valid, {us['acquisitions']} valid "
        f"acquisitions), live synthesis p50 {us['live_frame_ms_p50']:.2f} ms "
        f"p99 {us['live_frame_ms_p99']:.2f} ms, its loop missed {us['loop_miss_pct']:.2f} %",
        flush=True,
    )
    result = {
        "frame_ms_p50": round(synthesis["frame_ms_p50"], 3),
        "frame_ms_p99": round(synthesis["frame_ms_p99"], 3),
        "follower_miss_pct": round(alone["deadline_miss_pct"], 4),
        "follower_miss_pct_with_us": round(live["deadline_miss_pct"], 4),
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    import sys

    run(float(sys.argv[1]) if len(sys.argv) > 1 else 30.0)
