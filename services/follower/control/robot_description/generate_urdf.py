"""Author `iiwa14_probe.urdf` from the public LBR iiwa 14 R820 figures (DESIGN.md).

Run once (`python -m services.follower.control.robot_description.generate_urdf`) and commit the
result; the URDF is the single source for Pinocchio and MuJoCo. Written from the published
numbers only (joint origins, limits, link masses); centres of mass and inertias are
plausible solid-cylinder estimates, not KUKA's data.

Convention: at q = 0 the arm stands straight up along base z and every link frame is
parallel to the base frame; joint axes alternate z, y, z, −y, z, y, z (KUKA's A4 turns
opposite to A2), so all axes meet the vertical line (a_i = 0 in the DH table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

URDF_PATH = Path(__file__).with_name("iiwa14_probe.urdf")

JOINT_OFFSETS_M = (0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081)
FLANGE_OFFSET_M = 0.045
JOINT_AXES = ((0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (0, 1, 0), (0, 0, 1))
POSITION_LIMITS_DEG = (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0)
VELOCITY_LIMITS_DEG_S = (85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0)
TORQUE_LIMITS_NM = (320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0)
LINK_MASSES_KG = (7.050, 5.290, 5.689, 3.461, 4.123, 1.564, 2.458, 0.265)
LINK_RADII_M = (0.11, 0.09, 0.085, 0.075, 0.07, 0.065, 0.06, 0.05)
LINK_COM_OFFSETS_XY_M = (
    (-0.01, 0.0),
    (0.0, -0.02),
    (0.0, 0.02),
    (0.0, 0.02),
    (0.0, 0.02),
    (0.0, 0.015),
    (0.0, 0.0),
    (0.0, 0.0),
)
"""Off-axis centres of mass (the real links carry motors and housings to one side)."""

# Probe tool: 3D-printed flange adapter and a Clarius-PAL-class handheld probe.
ADAPTER_LENGTH_M = 0.020
ADAPTER_RADIUS_M = 0.040
ADAPTER_MASS_KG = 0.080
PROBE_LENGTH_M = 0.140
PROBE_SIZE_XY_M = (0.050, 0.030)
PROBE_MASS_KG = 0.310
FACE_WIDTH_M = 0.040
"""Linear-array footprint along the image lateral axis (tool x)."""
FACE_THICKNESS_M = 0.010
"""Footprint across the array (tool y); the face is a capsule of this diameter."""


@dataclass(frozen=True)
class Inertial:
    mass: float
    com: tuple[float, float, float]
    ixx: float
    iyy: float
    izz: float


def _cylinder(
    mass: float, radius: float, length: float, com_z: float, com_xy: tuple[float, float] = (0, 0)
) -> Inertial:
    """Solid cylinder along z: KUKA's inertia data is not public; this is plausible."""
    i_side = mass * (3 * radius**2 + length**2) / 12.0
    i_axis = 0.5 * mass * radius**2
    return Inertial(mass, (com_xy[0], com_xy[1], com_z), i_side, i_side, i_axis)


def _box(mass: float, sx: float, sy: float, sz: float, com_z: float) -> Inertial:
    return Inertial(
        mass,
        (0.0, 0.0, com_z),
        mass * (sy**2 + sz**2) / 12.0,
        mass * (sx**2 + sz**2) / 12.0,
        mass * (sx**2 + sy**2) / 12.0,
    )


def _fmt(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{v:.9g}" for v in values)


def _inertial_xml(inertial: Inertial) -> str:
    return (
        "    <inertial>\n"
        f'      <origin xyz="{_fmt(inertial.com)}" rpy="0 0 0"/>\n'
        f'      <mass value="{inertial.mass:.9g}"/>\n'
        f'      <inertia ixx="{inertial.ixx:.9g}" ixy="0" ixz="0" '
        f'iyy="{inertial.iyy:.9g}" iyz="0" izz="{inertial.izz:.9g}"/>\n'
        "    </inertial>\n"
    )


def _capsule_collision(radius: float, length: float, center_z: float) -> str:
    """URDF has no capsule; a cylinder is the portable primitive (MuJoCo keeps it)."""
    return (
        "    <collision>\n"
        f'      <origin xyz="0 0 {center_z:.9g}" rpy="0 0 0"/>\n'
        f'      <geometry><cylinder radius="{radius:.9g}" length="{length:.9g}"/></geometry>\n'
        "    </collision>\n"
    )


def _link(name: str, inertial: Inertial, collision: str = "") -> str:
    return f'  <link name="{name}">\n{_inertial_xml(inertial)}{collision}  </link>\n'


def _joint_xml(index: int) -> str:
    i = index + 1
    lim = math.radians(POSITION_LIMITS_DEG[index])
    vel = math.radians(VELOCITY_LIMITS_DEG_S[index])
    return (
        f'  <joint name="joint_a{i}" type="revolute">\n'
        f'    <parent link="link_{index}"/>\n'
        f'    <child link="link_{i}"/>\n'
        f'    <origin xyz="0 0 {JOINT_OFFSETS_M[index]:.9g}" rpy="0 0 0"/>\n'
        f'    <axis xyz="{_fmt(JOINT_AXES[index])}"/>\n'
        f'    <limit lower="{-lim:.9g}" upper="{lim:.9g}" '
        f'effort="{TORQUE_LIMITS_NM[index]:.9g}" velocity="{vel:.9g}"/>\n'
        '    <dynamics damping="0" friction="0"/>\n'
        "  </joint>\n"
    )


def _fixed_joint(name: str, parent: str, child: str, z: float) -> str:
    return (
        f'  <joint name="{name}" type="fixed">\n'
        f'    <parent link="{parent}"/>\n'
        f'    <child link="{child}"/>\n'
        f'    <origin xyz="0 0 {z:.9g}" rpy="0 0 0"/>\n'
        "  </joint>\n"
    )


def build_urdf() -> str:
    lengths = [*JOINT_OFFSETS_M, FLANGE_OFFSET_M]
    parts = ['<?xml version="1.0"?>\n', '<robot name="iiwa14_probe">\n']
    for i in range(8):
        length = lengths[i]
        radius = LINK_RADII_M[i]
        com_z = 0.5 * length
        inertial = _cylinder(LINK_MASSES_KG[i], radius, length, com_z, LINK_COM_OFFSETS_XY_M[i])
        # Capsule-like collision covering the link body, shortened to leave joint clearance.
        collision = _capsule_collision(radius * 0.8, max(length - 0.02, 0.01), com_z)
        parts.append(_link(f"link_{i}", inertial, collision))
        if i < 7:
            parts.append(_joint_xml(i))
    parts.append(_fixed_joint("flange_joint", "link_7", "flange", FLANGE_OFFSET_M))
    parts.append(_link("flange", Inertial(1e-6, (0.0, 0.0, 0.0), 1e-9, 1e-9, 1e-9)))
    parts.append(_fixed_joint("adapter_joint", "flange", "probe_adapter", 0.0))
    adapter = _cylinder(ADAPTER_MASS_KG, ADAPTER_RADIUS_M, ADAPTER_LENGTH_M, 0.5 * ADAPTER_LENGTH_M)
    parts.append(
        _link(
            "probe_adapter",
            adapter,
            _capsule_collision(ADAPTER_RADIUS_M, ADAPTER_LENGTH_M, 0.5 * ADAPTER_LENGTH_M),
        )
    )
    parts.append(_fixed_joint("probe_joint", "probe_adapter", "probe", ADAPTER_LENGTH_M))
    sx, sy = PROBE_SIZE_XY_M
    body_length = PROBE_LENGTH_M - FACE_THICKNESS_M
    probe_inertial = _box(PROBE_MASS_KG, sx, sy, PROBE_LENGTH_M, 0.5 * PROBE_LENGTH_M)
    face_radius = 0.5 * FACE_THICKNESS_M
    probe_collision = (
        "    <collision>\n"
        f'      <origin xyz="0 0 {0.5 * body_length:.9g}" rpy="0 0 0"/>\n'
        f'      <geometry><box size="{sx:.9g} {sy:.9g} {body_length:.9g}"/></geometry>\n'
        "    </collision>\n"
        '    <collision name="transducer_face">\n'
        f'      <origin xyz="0 0 {PROBE_LENGTH_M - face_radius:.9g}" '
        f'rpy="0 {math.pi / 2:.9g} 0"/>\n'
        f'      <geometry><cylinder radius="{face_radius:.9g}" '
        f'length="{FACE_WIDTH_M - FACE_THICKNESS_M:.9g}"/></geometry>\n'
        "    </collision>\n"
    )
    parts.append(_link("probe", probe_inertial, probe_collision))
    parts.append(_fixed_joint("tcp_joint", "probe", "tcp", PROBE_LENGTH_M))
    parts.append(_link("tcp", Inertial(1e-6, (0.0, 0.0, 0.0), 1e-9, 1e-9, 1e-9)))
    parts.append("</robot>\n")
    return "".join(parts)


def main() -> None:
    URDF_PATH.write_text(build_urdf())
    print(f"wrote {URDF_PATH}")


if __name__ == "__main__":
    main()
