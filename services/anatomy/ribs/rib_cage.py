"""A parametric rib cage (ribs 1–12, sternum, costal cartilages) placed inside a skin.

Anny has no bones, so pleura predicts the ribs from the skin and the rig: the thorax frame
(`thorax_frame.py`) gives the spine axis, the anterior direction and the jugular notch level;
each rib is a curve around the spine axis parametrised by its azimuth φ (0 = anterior midline,
90° = lateral, 180° = spine). Its radius is the skin's radius at that azimuth and height minus
the soft-tissue depth there; its height follows the anatomy of an adult male (design notes):

- ribs 1–7 meet the sternum through costal cartilage at notches placed below the jugular
  notch (rib 2 at the sternal angle, 5 cm below), ribs 8–10 join the cartilage above,
  11–12 float;
- the bony rib descends anteriorly: its plane is inclined by α (20° → 35° from rib 1 to 12)
  to the transverse plane about the costochondral junction, so the head lies higher;
- cartilages of the lower ribs rise medially to the sternum;
- rib bodies 1–1.5 cm tall, anterior intercostal spaces 1.5–2.5 cm, sternum (manubrium + body)
  about 18.6 cm for the 1.75 m reference male; every length scales with the torso length.

A fitted model uses the nominal parameters; a ground-truth subject adds `RibVariation`, the
per-subject rib variation independent of the skin.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from services.anatomy.ribs.skin_surface import SkinSurface
from services.anatomy.ribs.thorax_frame import ThoraxFrame

SIDES: tuple[str, str] = ("right", "left")


@dataclass(frozen=True)
class RibCageParameters:
    """Rib-layer proportions for the 1.75 m reference male (lengths scale with the torso)."""

    notch_below_jugular_m: tuple[float, ...] = (0.015, 0.050, 0.080, 0.109, 0.136, 0.159, 0.176)
    """Heights of the sternal ends of ribs 1–7 below the jugular notch."""
    cartilage_rise_m: tuple[float, ...] = (
        -0.006,
        0.0,
        0.004,
        0.007,
        0.010,
        0.018,
        0.028,
        0.035,
        0.040,
        0.040,
    )
    """How much the cartilage of ribs 1–10 rises from the costochondral joint to its anchor."""
    costochondral_azimuth_deg: tuple[float, ...] = (20, 24, 27, 30, 32, 35, 38, 45, 52, 58)
    floating_end_azimuth_deg: tuple[float, float] = (85.0, 100.0)
    """Anterior tips of ribs 11 and 12."""
    floating_end_below_rib10_m: tuple[float, float] = (0.035, 0.07)
    rib_height_m: tuple[float, ...] = (
        0.014,
        0.013,
        0.013,
        0.0125,
        0.012,
        0.012,
        0.012,
        0.011,
        0.011,
        0.010,
        0.009,
        0.008,
    )
    inclination_deg: tuple[float, ...] = tuple(float(a) for a in np.linspace(20.0, 35.0, 12))
    head_azimuth_deg: float = 165.0
    sternum_half_width_m: float = 0.014
    sternum_length_m: float = 0.186
    """Manubrium + body, from the jugular notch level."""
    xiphoid_length_m: float = 0.03
    tissue_depth_profile: tuple[tuple[float, float], ...] = (
        (0.0, 0.012),
        (15.0, 0.015),
        (30.0, 0.020),
        (60.0, 0.020),
        (90.0, 0.018),
        (130.0, 0.030),
        (180.0, 0.050),
    )
    """(azimuth deg, soft-tissue depth m) over the ribs: thin over the sternum, pectoral
    muscle and fat over the anterior ribs, back muscles behind."""
    min_inside_m: float = 0.006
    sample_step_deg: float = 2.0

    def tissue_depth(self, azimuth_deg: np.ndarray) -> np.ndarray:
        az, depth = np.array(self.tissue_depth_profile).T
        return np.interp(np.abs(azimuth_deg), az, depth)


@dataclass(frozen=True)
class RibVariation:
    """A subject's own rib cage relative to the one its skin predicts (ground truth only)."""

    vertical_offset_m: tuple[float, ...] = (0.0,) * 12
    width_scale: float = 1.0
    depth_scale: float = 1.0
    inclination_offset_deg: tuple[float, ...] = (0.0,) * 12
    tissue_offset_m: float = 0.0

    @staticmethod
    def sample(rng: np.random.Generator) -> RibVariation:
        """The design's spread: rib height ±5 mm, width/depth ±4 %, inclination ±3°, tissue
        ±5 mm (1 σ each, independent of the skin)."""
        return RibVariation(
            vertical_offset_m=tuple(float(x) for x in rng.normal(0.0, 0.005, 12)),
            width_scale=float(1.0 + rng.normal(0.0, 0.04)),
            depth_scale=float(1.0 + rng.normal(0.0, 0.04)),
            inclination_offset_deg=tuple(float(x) for x in rng.normal(0.0, 3.0, 12)),
            tissue_offset_m=float(rng.normal(0.0, 0.005)),
        )

    def as_dict(self) -> dict[str, object]:
        return {
            "vertical_offset_m": list(self.vertical_offset_m),
            "width_scale": self.width_scale,
            "depth_scale": self.depth_scale,
            "inclination_offset_deg": list(self.inclination_offset_deg),
            "tissue_offset_m": self.tissue_offset_m,
        }


@dataclass
class Rib:
    """One rib (bone and cartilage) with its superior and inferior border curves."""

    index: int
    side: str
    centre: np.ndarray
    superior: np.ndarray
    inferior: np.ndarray
    azimuth_deg: np.ndarray
    cartilage: np.ndarray
    """True where the sample is costal cartilage rather than bone."""
    height_m: float
    outward: np.ndarray
    """Unit radial direction away from the spine axis at each sample."""


@dataclass
class RibCage:
    ribs: dict[tuple[int, str], Rib]
    sternum: np.ndarray
    """Sternum centre polyline, jugular notch level down to the xiphoid tip."""
    sternum_half_width_m: float
    frame: ThoraxFrame
    parameters: RibCageParameters
    variation: RibVariation = field(default_factory=RibVariation)

    def rib(self, index: int, side: str) -> Rib:
        return self.ribs[(index, side)]


def _skin_radius(
    skin: SkinSurface, frame: ThoraxFrame, azimuth_deg: np.ndarray, height: np.ndarray, side: str
) -> np.ndarray:
    """Distance from the spine axis to the skin along the radial ray (NaN when missed)."""
    origins = frame.axis_point(height)
    directions = frame.radial_direction(np.radians(azimuth_deg), side)
    distance, _ = skin.cast(origins, directions)
    distance[~np.isfinite(distance)] = np.nan
    if np.isnan(distance).all():
        raise ValueError("rib rays miss the skin: is the thorax frame inside the body?")
    if np.isnan(distance).any():
        good = ~np.isnan(distance)
        distance = np.interp(np.arange(len(distance)), np.flatnonzero(good), distance[good])
    return distance


def _rib_points(
    skin: SkinSurface,
    frame: ThoraxFrame,
    params: RibCageParameters,
    variation: RibVariation,
    azimuth_deg: np.ndarray,
    height: np.ndarray,
    side: str,
) -> np.ndarray:
    r_skin = _skin_radius(skin, frame, azimuth_deg, height, side)
    r_rib = r_skin - params.tissue_depth(azimuth_deg) * frame.scale - variation.tissue_offset_m
    az = np.radians(azimuth_deg)
    along_anterior = r_rib * np.cos(az) * variation.depth_scale
    along_lateral = r_rib * np.sin(az) * variation.width_scale
    radius = np.hypot(along_anterior, along_lateral)
    limit = r_skin - params.min_inside_m
    shrink = np.where(radius > limit, limit / np.maximum(radius, 1e-9), 1.0)
    return (
        frame.axis_point(height)
        + np.multiply.outer(along_anterior * shrink, frame.anterior)
        + np.multiply.outer(along_lateral * shrink, frame.lateral(side))
    )


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _borders(
    centre: np.ndarray, frame: ThoraxFrame, height_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    tangent = np.gradient(centre, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    radial = centre - frame.closest_axis_point(centre)
    radial /= np.maximum(np.linalg.norm(radial, axis=1, keepdims=True), 1e-12)
    across = np.cross(radial, tangent)
    across /= np.maximum(np.linalg.norm(across, axis=1, keepdims=True), 1e-12)
    across *= np.sign(across @ frame.up)[:, None]
    half = 0.5 * height_m
    return centre + half * across, centre - half * across, radial


def _build_rib(
    index: int,
    side: str,
    skin: SkinSurface,
    frame: ThoraxFrame,
    params: RibCageParameters,
    variation: RibVariation,
    anchor: tuple[float, float] | None,
    floating_end: tuple[float, float] | None,
) -> Rib:
    """anchor = (azimuth deg, height) where the cartilage ends; floating_end for ribs 11–12."""
    s = frame.scale
    k = index - 1
    step = params.sample_step_deg
    alpha = np.radians(params.inclination_deg[k] + variation.inclination_offset_deg[k])
    if anchor is not None:
        phi_anchor, z_anchor = anchor
        phi_cc = float(params.costochondral_azimuth_deg[k])
        z_cc = z_anchor - params.cartilage_rise_m[k] * s
        n_cart = max(int(np.ceil((phi_cc - phi_anchor) / step)), 2)
        phi_cart = np.linspace(phi_anchor, phi_cc, n_cart, endpoint=False)
        z_cart = z_anchor - params.cartilage_rise_m[k] * s * _smoothstep(
            (phi_cart - phi_anchor) / (phi_cc - phi_anchor)
        )
    else:
        assert floating_end is not None
        phi_cc, z_cc = floating_end
        phi_cart = np.zeros(0)
        z_cart = np.zeros(0)
    n_bone = max(int(np.ceil((params.head_azimuth_deg - phi_cc) / step)) + 1, 2)
    phi_bone = np.linspace(phi_cc, params.head_azimuth_deg, n_bone)
    # the bony rib's plane is inclined about the costochondral joint: its height grows with the
    # distance behind the joint; two passes because that distance depends on the height
    z_bone = np.full(n_bone, z_cc)
    for _ in range(2):
        points = _rib_points(skin, frame, params, variation, phi_bone, z_bone, side)
        anterior = (points - frame.pelvis) @ frame.anterior
        z_bone = z_cc + np.tan(alpha) * (anterior[0] - anterior)
    bone = _rib_points(skin, frame, params, variation, phi_bone, z_bone, side)
    cart = (
        _rib_points(skin, frame, params, variation, phi_cart, z_cart, side)
        if len(phi_cart)
        else np.zeros((0, 3))
    )
    head = (
        frame.axis_point(z_bone[-1] + 0.005 * s)
        + 0.025 * s * frame.lateral(side)
        - 0.01 * s * frame.anterior
    )
    centre = np.vstack([cart, bone, head[None]])
    azimuth = np.concatenate([phi_cart, phi_bone, [180.0]])
    cartilage = np.concatenate([np.ones(len(phi_cart), bool), np.zeros(n_bone + 1, bool)])
    height = params.rib_height_m[k] * s
    superior, inferior, outward = _borders(centre, frame, height)
    return Rib(index, side, centre, superior, inferior, azimuth, cartilage, height, outward)


def _height_at_azimuth(rib: Rib, frame: ThoraxFrame, azimuth_deg: float) -> float:
    heights = frame.height_of(rib.centre)
    return float(np.interp(azimuth_deg, rib.azimuth_deg, heights))


def build_rib_cage(
    skin: SkinSurface,
    frame: ThoraxFrame,
    params: RibCageParameters | None = None,
    variation: RibVariation | None = None,
) -> RibCage:
    """Place ribs 1–12 on both sides, the sternum and the cartilages inside `skin`."""
    params = params or RibCageParameters()
    variation = variation or RibVariation()
    s = frame.scale
    top = frame.jugular_height_m - 0.005 * s
    bottom = frame.jugular_height_m - (params.sternum_length_m + params.xiphoid_length_m) * s
    sternum_heights = np.linspace(top, bottom, 40)
    sternum_radius = _skin_radius(skin, frame, np.zeros(40), sternum_heights, "left")
    sternum_radius -= params.tissue_depth(np.zeros(40)) * s + variation.tissue_offset_m
    sternum = frame.axis_point(sternum_heights) + np.multiply.outer(
        sternum_radius * variation.depth_scale, frame.anterior
    )
    ribs: dict[tuple[int, str], Rib] = {}
    for side in SIDES:
        for index in range(1, 13):
            k = index - 1
            offset = variation.vertical_offset_m[k]
            anchor = None
            floating = None
            if index <= 7:
                z = frame.jugular_height_m - params.notch_below_jugular_m[k] * s + offset
                r = float(_skin_radius(skin, frame, np.zeros(1), np.array([z]), side)[0])
                phi = float(
                    np.degrees(
                        np.arcsin(
                            min(
                                params.sternum_half_width_m
                                * s
                                * variation.width_scale
                                / max(r, 0.05),
                                0.5,
                            )
                        )
                    )
                )
                anchor = (phi, z)
            elif index <= 10:
                above = ribs[(index - 1, side)]
                phi = 0.5 * (above.azimuth_deg[0] + params.costochondral_azimuth_deg[k - 1])
                z = _height_at_azimuth(above, frame, phi)
                z -= 0.5 * (above.height_m + params.rib_height_m[k] * s) - offset
                anchor = (phi, z)
            else:
                rib10 = ribs[(10, side)]
                z10 = _height_at_azimuth(rib10, frame, params.costochondral_azimuth_deg[9])
                j = index - 11
                z = z10 - params.floating_end_below_rib10_m[j] * s + offset
                floating = (params.floating_end_azimuth_deg[j], z)
            ribs[(index, side)] = _build_rib(
                index, side, skin, frame, params, variation, anchor, floating
            )
    return RibCage(ribs, sternum, params.sternum_half_width_m * s, frame, params, variation)
