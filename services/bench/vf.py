"""Benchmark of the virtual-fixture step (position + orientation), per solver and on a
finely tessellated ~1 M-triangle tube mesh: `run(...) -> dict` (the CLI wires it).

Until the anatomy service exists the patient is `services.vf.synthetic_anatomy`: a chest
height-field skin with ribs 1-5 on both sides as the paper's elliptical tubes; the fitted
default patient (Anny skin + pleura's rib layer) replaces it here later.

The trajectory presses the probe down onto the chest and sweeps it head-to-foot across the
ribs of the right side and back, with the orientation reference wobbling outside the cones,
so both QPs are active much of the time. Timings are wall-clock per `step()` call
(perf_counter_ns), after a warm-up, on whatever machine runs it.
"""

from __future__ import annotations

import gc
import io
import math
import time
from typing import Any

import numpy as np

from services.vf.fixture_geometry import FixtureGeometry
from services.vf.params import VFParams
from services.vf.qp_solver import DEFAULT_SOLVER, SOLVERS
from services.vf.rotations import mat_to_quat, so3_exp
from services.vf.synthetic_anatomy import chest_height, synthetic_model
from services.vf.virtual_fixtures import VirtualFixtures


def crossing_trajectory(steps: int, dt: float = 0.001) -> list[tuple[tuple, tuple, float]]:
    """(position, quaternion, t) references: over ribs 1-4 of the right side and back."""
    out = []
    for i in range(steps):
        t = i * dt
        ph = 2.0 * math.pi * i / steps
        x = -0.09 + 0.01 * math.sin(3 * ph)
        y = 0.10 - 0.045 * (1 - math.cos(ph))
        z = float(chest_height(np.array(x), np.array(y))) + 0.002 + 0.004 * math.sin(5 * ph)
        # probe z into the body (world −z), wobbling ±0.6 rad about x and y
        tilt = so3_exp((0.6 * math.sin(7 * ph), 0.6 * math.cos(4 * ph), 0.3 * math.sin(ph)))
        base = (1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0)  # 180° about x
        r = _mul(base, tilt)
        out.append(((x, y, z), mat_to_quat(r), t))
    return out


def _mul(a: tuple, b: tuple) -> tuple:
    return tuple(
        sum(a[3 * i + k] * b[3 * k + j] for k in range(3)) for i in range(3) for j in range(3)
    )


def _time_steps(vf: VirtualFixtures, traj: list, warmup: int = 200) -> dict[str, Any]:
    p0, q0, _ = traj[0]
    vf.reset(p0, q0)
    for p, q, t in traj[:warmup]:
        vf.step(p, q, t)
    vf.reset(p0, q0)
    ns = np.empty(len(traj))
    act_p = act_o = 0
    clock = time.perf_counter_ns
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for i, (p, q, t) in enumerate(traj):
            t0 = clock()
            r = vf.step(p, q, t)
            ns[i] = clock() - t0
            act_p += r.position_active
            act_o += r.orientation_active
    finally:
        if gc_was:
            gc.enable()
    us = ns / 1000.0
    return {
        "p50": float(np.percentile(us, 50)),
        "p99": float(np.percentile(us, 99)),
        "max": float(us.max()),
        "position_active_fraction": act_p / len(traj),
        "orientation_active_fraction": act_o / len(traj),
        "failed_solves": vf.failed_solves,
    }


def _swap_timing(geom: FixtureGeometry, params: VFParams, traj: list) -> dict[str, float]:
    """Cost of the swap itself (inside the loop) and of loading a shipped npz (outside)."""
    buf = io.BytesIO()
    geom.to_npz(buf)
    buf.seek(0)
    t0 = time.perf_counter()
    other = FixtureGeometry.from_npz(buf)
    load_s = time.perf_counter() - t0
    vf = VirtualFixtures(geom, params)
    p0, q0, _ = traj[0]
    vf.reset(p0, q0)
    worst = 0.0
    for i, (p, q, t) in enumerate(traj[:200]):
        vf.step(p, q, t)
        if i % 20 == 10:
            t0 = time.perf_counter_ns()
            vf.swap_geometry(other if i % 40 == 10 else geom)
            worst = max(worst, (time.perf_counter_ns() - t0) / 1000.0)
    return {"swap_us": worst, "npz_load_s": load_s}


def run(
    steps: int = 3000,
    solvers: tuple[str, ...] = tuple(SOLVERS),
    fine_mesh: bool = True,
    fine_triangles: int = 1_000_000,
    params: VFParams | None = None,
) -> dict[str, Any]:
    """Benchmark; returns the JSON fields of `pleura bench vf` plus details."""
    params = params or VFParams()
    traj = crossing_trajectory(steps)
    model = synthetic_model()
    t0 = time.perf_counter()
    geom = FixtureGeometry.build(model, params)
    build_s = time.perf_counter() - t0
    per: dict[str, dict[str, Any]] = {}
    for name in solvers:
        per[name] = _time_steps(VirtualFixtures(geom, params, solver=name), traj)
    default = DEFAULT_SOLVER if DEFAULT_SOLVER in per else next(iter(per))
    swap = _swap_timing(geom, params, traj)
    out: dict[str, Any] = {
        "step_us_p50": per[default]["p50"],
        "step_us_p99": per[default]["p99"],
        "triangles": geom.topology.n_triangles,
        "solver": default,
        "osqp_us_p99": per.get("osqp", {}).get("p99"),
        "daqp_us_p99": per.get("daqp", {}).get("p99"),
        "quadprog_us_p99": per.get("quadprog", {}).get("p99"),
        "step_us_p99_1m": None,
        "build_s": build_s,
        "swap_us": swap["swap_us"],
        "npz_load_s": swap["npz_load_s"],
        "per_solver": per,
        "model": "synthetic chest + 10 rib tubes (anatomy service's default patient replaces it)",
    }
    if fine_mesh:
        # n_around × (samples − 1) × 2 × 10 tubes ≈ fine_triangles
        n_around = max(16, round(math.sqrt(fine_triangles / 100.0)))
        samples = int(fine_triangles / (20 * n_around)) + 1
        fine = synthetic_model(n_around=n_around, samples=samples, model_id="synthetic-1m")
        t0 = time.perf_counter()
        fgeom = FixtureGeometry.build(fine, params)
        out["build_s_1m"] = time.perf_counter() - t0
        out["triangles_1m"] = fgeom.topology.n_triangles
        res = _time_steps(VirtualFixtures(fgeom, params, solver=default), traj)
        out["step_us_p99_1m"] = res["p99"]
        out["step_us_p50_1m"] = res["p50"]
        out["per_solver"]["1m_" + default] = res
    return out
