"""MuJoCo scene of the follower site: iiwa + probe on a pedestal, facing a standing patient.

Built from the one URDF with MjSpec (no second robot description), plus what simulation
needs: torque actuators at the URDF effort limits, a force/torque sensor at the flange, a
pedestal, a floor and the patient's skin as a height field (see `patient_surface`).

Soft tissue. MuJoCo reports one contact per height-field prism under the probe (5 to 18
for the 40 × 10 mm face, varying with position and load, measured), so a soft solref on
the contact would make the tissue stiffness depend on the grid and on where the probe
sits. Instead the skin patch is a body on a slide joint along its outward normal with a
spring and damper: that joint is the tissue (lumped, linear, known), and the probe–skin
contact itself is made stiff (solref 5 ms ≈ 5 physics steps, critically damped; solimp
0.95–0.99) so it adds almost nothing (measured < 0.01 mm at 10 N). Defaults: 1500 N/m and
30 N·s/m on a 0.2 kg patch, i.e. 3.3 mm at 5 N and 6.7 mm at 10 N ("a few mm at a few N",
as soft tissue over the ribs under a probe) with a damping ratio of about 0.9, so impacts
ring little. The patch is gravity-compensated, so only the probe loads the spring.
Limits of the lumped model: the whole patch moves, along its mean normal only (exact where
the skin faces the robot, stiffer by 1/cos² of the angle where it is oblique), and the
skin does not shear sideways; tests/follower/control/test_contact.py measures the stiffness.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from services.follower.control.robot_description import (
    FACE_COLLISION,
    JOINT_NAMES,
    PROBE_BODY,
    TCP_FRAME,
    URDF_PATH,
)
from services.follower.simulation.patient_surface import HeightField, default_chest_surface

ROBOT_GROUP = 2
"""Contype bit of the robot: robot geoms collide with the environment, not each other."""
WORLD_GROUP = 1


@dataclass(frozen=True)
class TissueParameters:
    """Lumped soft tissue under the probe (see module docstring for why lumped)."""

    stiffness: float = 1500.0
    """N/m: 3.3 mm at 5 N, 6.7 mm at 10 N."""
    damping: float = 30.0
    """N·s/m: damping ratio ≈ 0.9 with `mass`."""
    mass: float = 0.2
    """kg of skin patch that moves with the indentation (the tissue's effective mass)."""
    travel: float = 0.04
    """m of indentation before the patch hits its stop (ribs)."""
    friction: float = 0.2
    """Gel-lubricated skin."""
    contact_solref: tuple[float, float] = (0.005, 1.0)
    contact_solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 0.001, 0.5, 2.0)


@dataclass(frozen=True)
class SceneOptions:
    timestep: float = 0.001
    """1 kHz physics, the control rate: one controller step per physics step."""
    joint_damping: float = 0.0
    """N·m·s/rad. Zero so the closed loop is the impedance law's (the real arm's friction is
    compensated by KUKA's firmware); raise it to study unmodelled friction."""
    armature: float = 0.0
    """kg·m² of rotor inertia on each joint; give the same value to `RobotModel`."""
    pedestal_height: float = 1.0
    """The robot base is 1 m above the floor, as the anatomy site's room has it."""
    tissue: TissueParameters = field(default_factory=TissueParameters)
    solver_iterations: int = 20
    home_q: tuple[float, ...] | None = None


@dataclass
class MujocoScene:
    """The compiled model and the indices a simulation loop needs."""

    model: mujoco.MjModel
    skin: HeightField
    joint_qpos: np.ndarray
    joint_dof: np.ndarray
    skin_qpos: int
    skin_dof: int
    tcp_site: int
    flange_site: int
    force_sensor_adr: int
    torque_sensor_adr: int
    tool_body: int
    options: SceneOptions

    def skin_indentation(self, data: mujoco.MjData) -> float:
        """How far the probe has pushed the skin in (m, ≥ 0 when pressed)."""
        return float(-data.qpos[self.skin_qpos])

    def tcp_pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        return data.site_xpos[self.tcp_site].copy(), data.site_xmat[self.tcp_site].reshape(3, 3)


def build_scene(
    skin: HeightField | None = None,
    options: SceneOptions | None = None,
    urdf_path: Path | str = URDF_PATH,
) -> MujocoScene:
    """Compile the scene. `skin` is the ground-truth skin (default: the analytic chest)."""
    skin = skin or default_chest_surface()
    options = options or SceneOptions()
    spec = build_spec(skin, options, urdf_path)
    model = spec.compile()
    return _index(model, skin, options)


def build_spec(
    skin: HeightField, options: SceneOptions, urdf_path: Path | str = URDF_PATH
) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(urdf_path))
    spec.compiler.fusestatic = False  # keep flange/probe/tcp bodies: sensor and TCP sites
    spec.compiler.discardvisual = False
    spec.modelname = "pleura_follower"
    _set_options(spec, options)
    _configure_robot(spec, options)
    _add_environment(spec, options)
    _add_skin(spec, skin, options.tissue)
    return spec


def _set_options(spec: mujoco.MjSpec, options: SceneOptions) -> None:
    spec.option.timestep = options.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.iterations = options.solver_iterations
    spec.option.ls_iterations = 10
    spec.option.gravity = [0.0, 0.0, -9.81]


def _configure_robot(spec: mujoco.MjSpec, options: SceneOptions) -> None:
    for name in JOINT_NAMES:
        joint = spec.joint(name)
        joint.damping = [options.joint_damping, 0.0, 0.0]  # MuJoCo 4: polynomial
        joint.armature = options.armature
        joint.frictionloss = 0.0
        limit = float(joint.actfrcrange[1])  # the URDF effort limit
        actuator = spec.add_actuator(
            name=f"motor_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        actuator.set_to_motor()
        if limit <= 0:
            raise ValueError(f"{name} has no effort limit in the URDF")
        actuator.ctrllimited = True
        actuator.ctrlrange = [-limit, limit]
    for geom in spec.geoms:
        geom.contype = ROBOT_GROUP
        geom.conaffinity = WORLD_GROUP
        geom.friction = [0.2, 0.005, 0.0001]
        if geom.name == FACE_COLLISION:
            # the URDF's cylinder stands for the rounded array face: a capsule 40 × 10 mm
            geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            geom.rgba = [0.2, 0.6, 0.9, 1.0]
    tool = spec.body(PROBE_BODY)
    tool.add_site(name="flange_ft", pos=[0, 0, 0], size=[0.01, 0, 0])
    spec.body(TCP_FRAME).add_site(name="tcp", pos=[0, 0, 0], size=[0.004, 0, 0])
    spec.add_sensor(
        name="flange_force",
        type=mujoco.mjtSensor.mjSENS_FORCE,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname="flange_ft",
    )
    spec.add_sensor(
        name="flange_torque",
        type=mujoco.mjtSensor.mjSENS_TORQUE,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname="flange_ft",
    )


def _add_environment(spec: mujoco.MjSpec, options: SceneOptions) -> None:
    world = spec.worldbody
    h = options.pedestal_height
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[3, 3, 0.1],
        pos=[0, 0, -h],
        contype=WORLD_GROUP,
        conaffinity=ROBOT_GROUP,
        rgba=[0.8, 0.8, 0.8, 1],
    )
    world.add_geom(
        name="pedestal",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.2, 0.2, h / 2 - 0.001],
        pos=[0, 0, -h / 2 - 0.001],
        contype=WORLD_GROUP,
        conaffinity=ROBOT_GROUP,
        rgba=[0.3, 0.3, 0.35, 1],
    )
    world.add_light(name="key", pos=[0.5, -1.0, 2.0], dir=[0.0, 0.4, -1.0])


def _add_skin(spec: mujoco.MjSpec, skin: HeightField, tissue: TissueParameters) -> None:
    heights = np.asarray(skin.heights, float)
    low, high = float(heights.min()), float(heights.max())
    span = max(high - low, 1e-6)
    rx, ry = skin.half_extent
    spec.add_hfield(
        name="skin",
        size=[rx, ry, span, skin.base_thickness],
        nrow=skin.nrow,
        ncol=skin.ncol,
        userdata=((heights - low) / span).ravel().tolist(),
    )
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(skin.rotation).ravel())
    body = spec.worldbody.add_body(
        name="skin", pos=skin.center.tolist(), quat=quat.tolist(), gravcomp=1.0
    )
    body.add_joint(
        name="tissue",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0, 0, 1],
        stiffness=[tissue.stiffness, 0.0, 0.0],
        damping=[tissue.damping, 0.0, 0.0],
        springref=0.0,
        limited=True,
        range=[-tissue.travel, 0.01],
    )
    body.add_geom(
        name="skin",
        type=mujoco.mjtGeom.mjGEOM_HFIELD,
        hfieldname="skin",
        pos=[0, 0, low],
        contype=WORLD_GROUP,
        conaffinity=ROBOT_GROUP,
        priority=1,
        friction=[tissue.friction, 0.005, 0.0001],
        solref=list(tissue.contact_solref),
        solimp=list(tissue.contact_solimp),
        rgba=[0.93, 0.76, 0.65, 1],
        mass=0.0,
    )
    body.mass = tissue.mass
    body.inertia = [1e-3, 1e-3, 1e-3]
    body.explicitinertial = True
    _add_patient_visual(spec, skin)


def _add_patient_visual(spec: mujoco.MjSpec, skin: HeightField) -> None:
    """A standing T-pose silhouette behind the skin patch (visual group 1, no contacts)."""
    c = skin.center - 0.08 * skin.outward_normal
    visual = {"contype": 0, "conaffinity": 0, "group": 1, "rgba": [0.93, 0.76, 0.65, 0.5]}
    world = spec.worldbody
    cap = mujoco.mjtGeom.mjGEOM_CAPSULE
    world.add_geom(
        name="torso",
        type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
        size=[0.09, 0.16, 0.3],
        pos=[c[0] + 0.02, c[1], c[2] - 0.05],
        **visual,
    )
    world.add_geom(
        name="head",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[0.1, 0, 0],
        pos=[c[0], c[1], c[2] + 0.45],
        **visual,
    )
    world.add_geom(
        name="arms",
        type=cap,
        size=[0.045, 0.75, 0],
        pos=[c[0], c[1], c[2] + 0.22],
        euler=[90, 0, 0],
        **visual,
    )
    for side in (-1, 1):
        world.add_geom(
            name=f"leg_{side}",
            type=cap,
            size=[0.07, 0.4, 0],
            pos=[c[0], c[1] + side * 0.1, c[2] - 0.8],
            **visual,
        )


def _index(model: mujoco.MjModel, skin: HeightField, options: SceneOptions) -> MujocoScene:
    joint_ids = [model.joint(n).id for n in JOINT_NAMES]
    tissue = model.joint("tissue")
    force = model.sensor("flange_force")
    torque = model.sensor("flange_torque")
    return MujocoScene(
        model=model,
        skin=skin,
        joint_qpos=np.array([model.jnt_qposadr[j] for j in joint_ids]),
        joint_dof=np.array([model.jnt_dofadr[j] for j in joint_ids]),
        skin_qpos=int(model.jnt_qposadr[tissue.id]),
        skin_dof=int(model.jnt_dofadr[tissue.id]),
        tcp_site=model.site("tcp").id,
        flange_site=model.site("flange_ft").id,
        force_sensor_adr=int(model.sensor_adr[force.id]),
        torque_sensor_adr=int(model.sensor_adr[torque.id]),
        tool_body=model.body(PROBE_BODY).id,
        options=options,
    )
