"""The URDF holds the public iiwa 14 figures; Pinocchio and MuJoCo agree on its dynamics."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from services.follower.control.robot_description import URDF_PATH, generate_urdf
from services.follower.control.robot_model import RobotModel
from services.follower.simulation.mujoco_scene import SceneOptions, build_scene
from services.geometry import so3

REL_TOL = 1e-6


def test_committed_urdf_is_what_the_generator_writes():
    assert URDF_PATH.read_text() == generate_urdf.build_urdf()


def test_urdf_carries_the_public_figures(model: RobotModel):
    assert model.n_joints == 7
    np.testing.assert_allclose(
        np.degrees(model.q_upper), [170, 120, 170, 120, 170, 120, 175], atol=1e-6
    )
    np.testing.assert_allclose(model.tau_limit, [320, 320, 176, 176, 110, 40, 40])
    np.testing.assert_allclose(
        np.degrees(model.dq_limit), [85, 85, 100, 75, 130, 135, 135], atol=1e-6
    )
    masses = [inertia.mass for inertia in model.model.inertias][1:]
    # link 7 carries flange, adapter and probe (fixed joints merged by Pinocchio)
    np.testing.assert_allclose(masses[:6], [5.290, 5.689, 3.461, 4.123, 1.564, 2.458])
    # straight up at q = 0: d1 + d3 + d5 + d7 = 0.36 + 0.42 + 0.40 + 0.126 to the flange
    flange, _ = model.frame_pose(np.zeros(7), "flange")
    np.testing.assert_allclose(flange, [0, 0, 1.306], atol=1e-12)


def test_tcp_frame_is_the_transducer_face(model: RobotModel):
    q = np.zeros(7)
    flange_p, flange_r = model.frame_pose(q, "flange")
    tcp_p, tcp_r = model.tcp_pose(q)
    np.testing.assert_allclose(tcp_r, flange_r)  # z out of the face, along the flange z
    assert tcp_p[2] - flange_p[2] == pytest.approx(0.16)  # adapter 20 mm + probe 140 mm


def _mujoco_terms(scene, data, q, dq):
    data.qpos[scene.joint_qpos] = q
    data.qvel[:] = 0.0
    data.qvel[scene.joint_dof] = dq
    mujoco.mj_forward(scene.model, data)
    full = np.zeros((scene.model.nv, scene.model.nv))
    mujoco.mj_fullM(scene.model, data, full)
    dofs = scene.joint_dof
    jacp = np.zeros((3, scene.model.nv))
    jacr = np.zeros((3, scene.model.nv))
    mujoco.mj_jacSite(scene.model, data, jacp, jacr, scene.tcp_site)
    return (
        full[np.ix_(dofs, dofs)],
        data.qfrc_bias[dofs].copy(),
        np.vstack([jacp, jacr])[:, dofs],
        data.site_xpos[scene.tcp_site].copy(),
        data.site_xmat[scene.tcp_site].reshape(3, 3).copy(),
    )


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12))


@pytest.mark.parametrize("armature", [0.0, 0.1])
def test_pinocchio_and_mujoco_agree_at_random_configurations(armature: float):
    """M, g, TCP Jacobian (and C q̇) within 1e-6 relative, with armature matched in both."""
    model = RobotModel(armature=armature)
    scene = build_scene(options=SceneOptions(armature=armature))
    data = mujoco.MjData(scene.model)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(model.q_lower, model.q_upper)
        dq = rng.uniform(-1.0, 1.0, 7)
        mass, _, jac, tcp_p, tcp_r = _mujoco_terms(scene, data, q, np.zeros(7))
        gravity = data.qfrc_bias[scene.joint_dof].copy()
        _, bias, _, _, _ = _mujoco_terms(scene, data, q, dq)
        dyn = model.compute(q, dq)
        assert _rel(dyn.mass_matrix, mass) <= REL_TOL
        assert _rel(model.gravity(q), gravity) <= REL_TOL
        assert _rel(dyn.jacobian, jac) <= REL_TOL
        assert _rel(dyn.nonlinear_effects, bias) <= REL_TOL
        np.testing.assert_allclose(dyn.tcp_position, tcp_p, atol=1e-9)
        np.testing.assert_allclose(dyn.tcp_rotation, tcp_r, atol=1e-9)


def test_task_space_quantities_are_consistent(model: RobotModel, q_home: np.ndarray):
    dq = np.linspace(-0.3, 0.3, 7)
    dyn = model.compute(q_home, dq)
    minv = np.linalg.inv(dyn.mass_matrix)
    np.testing.assert_allclose(dyn.mass_matrix_inv, minv, rtol=1e-9, atol=1e-12)
    lam = np.linalg.inv(dyn.jacobian @ minv @ dyn.jacobian.T)
    assert _rel(dyn.task_inertia, lam) < 1e-4  # 1e-6 singularity damping
    np.testing.assert_allclose(
        dyn.task_inertia_sqrt @ dyn.task_inertia_sqrt.T, dyn.task_inertia, atol=1e-12
    )
    np.testing.assert_allclose(dyn.jacobian_bar_t, dyn.task_inertia @ dyn.jacobian @ minv,
                               atol=1e-9)
    np.testing.assert_allclose(dyn.tcp_twist, dyn.jacobian @ dq)
    np.testing.assert_allclose(dyn.nonlinear_effects,
                               pin.rnea(model.model, model.data, q_home, dq, np.zeros(7)))


def test_home_pose_reaches_the_chest_comfortably(model: RobotModel, q_home: np.ndarray):
    """Home is inside the joint limits with margin and away from singularities."""
    margin = np.minimum(q_home - model.q_lower, model.q_upper - q_home)
    assert margin.min() > math.radians(15)
    jac = model.jacobian(q_home)
    assert np.linalg.svd(jac, compute_uv=False).min() > 0.05


def test_compute_is_fast_enough_for_1khz(model: RobotModel, q_home: np.ndarray):
    """Everything the controller needs per cycle: measured, target well under 100 µs on a
    quiet core (the bound here is loose: the test machine is shared)."""
    import time

    dq = np.full(7, 0.1)
    for _ in range(200):
        model.compute(q_home, dq)
    samples = []
    for _ in range(2000):
        t0 = time.perf_counter()
        model.compute(q_home, dq)
        samples.append(time.perf_counter() - t0)
    p50 = float(np.percentile(samples, 50)) * 1e6
    print(f"RobotModel.compute p50 {p50:.1f} µs")
    assert p50 < 250.0


@pytest.mark.parametrize("patch_xy", [(0.09, 0.0), (-0.09, 0.0), (0.09, 0.09), (-0.09, 0.09)])
def test_the_four_lus_points_of_the_default_chest_are_reachable(model, q_home, patch_xy):
    """Mid-clavicular line (±9 cm), 4th and 2nd intercostal heights (0 and +9 cm): the
    probe along the skin normal, within the joint limits with margin."""
    from services.follower.simulation.patient_surface import default_chest_surface

    skin = default_chest_surface()
    point = skin.surface_point(*patch_xy)
    z_tool = -skin.surface_normal(*patch_xy)
    x_hint = np.cross(np.array([0.0, 0.0, 1.0]), z_tool)  # image lateral axis horizontal
    rotation = so3.to_matrix_array(so3.frame(z_tool, x_hint))
    q = model.inverse_kinematics(point, rotation, q_home, iterations=400)
    reached, reached_r = model.tcp_pose(q)
    assert np.linalg.norm(reached - point) < 1e-4
    assert np.linalg.norm(pin.log3(rotation @ reached_r.T)) < 1e-3
    margin = np.minimum(q - model.q_lower, model.q_upper - q)
    assert margin.min() > math.radians(10)
