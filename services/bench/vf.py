"""Benchmark of the virtual-fixture step (position + orientation), per solver and on a
finely tessellated ~1 M-triangle tube mesh: `run(...) -> dict` (the CLI wires it).

The patient is the fitted default patient (`make demo`'s: Anny skin + pleura's rib layer,
fitted once by the anatomy site and kept in runs/subjects/default/fitted_model.npz). Its
trajectory starts at the right ICS2 exam point, presses the probe 0-6 mm into the skin and
sweeps it down across rib 3 to the right ICS4 point and back, the orientation reference
wobbling ±0.6 rad out of the skin frame, so both QPs are active much of the time. The same
is reported on the synthetic chest (`services.anatomy.synthetic.synthetic_anatomy`, 57 600
triangles), whose tubes are re-tessellated to about 1 M triangles for the mesh-size row.
Timings are wall-clock per `step()` call (perf_counter_ns), after a warm-up, GC off, on whatever
machine runs it.
"""

from __future__ import annotations

import gc
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

import schemas
from services.anatomy.synthetic.synthetic_anatomy import chest_height, synthetic_model
from services.follower.site.geometry_files import read_geometry, write_geometry
from services.geometry.so3 import frame_matrix, from_matrix, matrix_compose, matrix_exp
from services.vf.fixture_geometry import FixtureGeometry
from services.vf.params import VFParams
from services.vf.qp_solver import DEFAULT_SOLVER, SOLVERS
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
        tilt = matrix_exp((0.6 * math.sin(7 * ph), 0.6 * math.cos(4 * ph), 0.3 * math.sin(ph)))
        base = (1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0)  # 180° about x
        r = matrix_compose(base, tilt)
        out.append(((x, y, z), from_matrix(r), t))
    return out


def skin_trajectory(
    model: schemas.AnatomyModel, steps: int, dt: float = 0.001
) -> list[tuple[tuple, tuple, float]]:
    """(position, quaternion, t): right ICS2 → across rib 3 → right ICS4 → back, pressed
    into the skin, on a fitted model (the local skin plane from the 12 nearest vertices)."""
    points = {p.name: p for p in model.exam_points}
    a, b = points["right_ics2_mcl"], points["right_ics4_mcl"]
    pa, pb = np.array(a.position), np.array(b.position)
    skin = np.asarray(model.skin_vertices)
    tree = cKDTree(skin)
    out = []
    for i in range(steps):
        ph = 2.0 * math.pi * i / steps
        w = 0.5 * (1.0 - math.cos(ph))  # 0 → 1 → 0
        n = (1.0 - w) * np.array(a.normal) + w * np.array(b.normal)
        n /= np.linalg.norm(n)
        rib = (1.0 - w) * np.array(a.rib_direction) + w * np.array(b.rib_direction)
        p = (1.0 - w) * pa + w * pb + 0.01 * math.sin(3 * ph) * rib
        _, idx = tree.query(p, k=12)
        p = p + n * float(np.mean((skin[idx] - p) @ n))  # onto the local skin plane
        p = p - n * (0.003 + 0.003 * math.sin(5 * ph))  # pressed 0-6 mm in
        frame = frame_matrix(tuple(-n), tuple(rib))  # probe z into the body
        assert frame is not None
        tilt = matrix_exp((0.6 * math.sin(7 * ph), 0.6 * math.cos(4 * ph), 0.3 * math.sin(ph)))
        out.append((tuple(p.tolist()), from_matrix(matrix_compose(frame, tilt)), i * dt))
    return out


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
    """Cost of the swap itself (inside the loop) and of mapping the files a follower's
    worker writes (in the loop's process, outside the cycle)."""
    with tempfile.TemporaryDirectory(prefix="pleura-bench-vf-") as directory:
        write_geometry(geom, directory)
        t0 = time.perf_counter()
        other = read_geometry(directory, mmap=True)
        load_s = time.perf_counter() - t0
        return _swaps(geom, other, params, traj, load_s)


def _swaps(
    geom: FixtureGeometry, other: FixtureGeometry, params: VFParams, traj: list, load_s: float
) -> dict[str, float]:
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
    return {"swap_us": worst, "mapped_load_s": load_s}


def default_patient_model() -> schemas.AnatomyModel:
    """The fitted default patient (synthesised and fitted on first use, then kept)."""
    from services.anatomy.service.model_io import load_model
    from services.demo.default_patient import default_patient, fitted_model

    return load_model(fitted_model(default_patient(Path("runs"))))


def _per_solver(geom: FixtureGeometry, params: VFParams, traj: list,
                solvers: tuple[str, ...]) -> dict[str, dict[str, Any]]:  # fmt: skip
    return {name: _time_steps(VirtualFixtures(geom, params, solver=name), traj)
            for name in solvers}  # fmt: skip


def run(
    steps: int = 3000,
    solvers: tuple[str, ...] = tuple(SOLVERS),
    fine_mesh: bool = True,
    fine_triangles: int = 1_000_000,
    params: VFParams | None = None,
    model: schemas.AnatomyModel | None = None,
) -> dict[str, Any]:
    """Benchmark; returns the JSON fields of `pleura bench vf` plus details. `model`:
    the patient (default: the fitted default patient)."""
    params = params or VFParams()
    model = model or default_patient_model()
    traj = skin_trajectory(model, steps)
    t0 = time.perf_counter()
    geom = FixtureGeometry.build(model, params)
    build_s = time.perf_counter() - t0
    per = _per_solver(geom, params, traj, solvers)
    default = DEFAULT_SOLVER if DEFAULT_SOLVER in per else next(iter(per))
    swap = _swap_timing(geom, params, traj)
    synth_traj = crossing_trajectory(steps)
    synth = FixtureGeometry.build(synthetic_model(), params)
    per_synth = _per_solver(synth, params, synth_traj, solvers)
    out: dict[str, Any] = {
        "step_us_p50": per[default]["p50"],
        "step_us_p99": per[default]["p99"],
        "triangles": geom.topology.n_triangles,
        "solver": default,
        "osqp_us_p99": per.get("osqp", {}).get("p99"),
        "daqp_us_p99": per.get("daqp", {}).get("p99"),
        "quadprog_us_p99": per.get("quadprog", {}).get("p99"),
        "active_set_us_p99": per.get("active-set", {}).get("p99"),
        "step_us_p99_1m": None,
        "position_active_fraction": per[default]["position_active_fraction"],
        "orientation_active_fraction": per[default]["orientation_active_fraction"],
        "build_s": build_s,
        "swap_us": swap["swap_us"],
        "mapped_load_s": swap["mapped_load_s"],
        "synthetic_triangles": synth.topology.n_triangles,
        "synthetic_step_us_p50": per_synth[default]["p50"],
        "synthetic_step_us_p99": per_synth[default]["p99"],
        "per_solver": per,
        "per_solver_synthetic": per_synth,
        "model": f"fitted default patient {model.model_id} ({len(model.tubes)} rib tubes)",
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
        res = _time_steps(VirtualFixtures(fgeom, params, solver=default), synth_traj)
        out["step_us_p99_1m"] = res["p99"]
        out["step_us_p50_1m"] = res["p50"]
        out["per_solver_synthetic"]["1m_" + default] = res
    return out
