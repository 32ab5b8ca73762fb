"""Simulated B-mode frames on a flat ribbed phantom: what the image shows and its validity."""

from __future__ import annotations

import math

import numpy as np
import pytest


def _band(image: np.ndarray, depth_m: float, half_m: float = 0.0006) -> float:
    """Mean grey of the rows within ±half_m of depth_m (70 mm image)."""
    dz = 0.070 / image.shape[0]
    r0, r1 = int((depth_m - half_m) / dz), int(np.ceil((depth_m + half_m) / dz))
    return float(image[r0 : r1 + 1].mean())


def _peak(image: np.ndarray, depth_m: float, half_m: float = 0.001) -> float:
    """Brightest row mean within ±half_m of depth_m: an interface's echo."""
    dz = 0.070 / image.shape[0]
    r0, r1 = int((depth_m - half_m) / dz), int(np.ceil((depth_m + half_m) / dz))
    return float(image[r0 : r1 + 1].mean(axis=1).max())


def test_intercostal_normal_probe_gives_a_valid_frame(frame_at, poses) -> None:
    frame = frame_at(indentation_m=0.002)
    v = frame.validity
    assert v.in_contact and v.valid, v.reason
    assert v.visible_fraction >= 0.8
    assert abs(v.tilt_rad) < math.radians(1.0)
    image = frame.image
    assert image.shape == (256, 128) and image.dtype == np.uint8
    # The pleura: a bright line at its rest depth less the 2 mm the face presses in.
    pleura = poses.pleura_rest_depth - 0.002
    assert np.allclose(frame.lines.pleura_m, pleura, atol=2e-4)
    line = _peak(image, pleura)
    assert line > 200
    assert line > _band(image, pleura - 0.004, 0.001) + 40  # brighter than the muscle above
    # Below it aerated lung: dark, with an A-line at twice the face–pleura distance.
    lung = _band(image, 1.5 * pleura, 0.002)
    assert lung < 60
    assert _peak(image, 2 * pleura) > lung + 60
    assert _peak(image, 3 * pleura) > lung + 25
    assert _peak(image, 2 * pleura) > _peak(image, 3 * pleura)  # the repeats fade


def test_over_a_rib_the_frame_is_shadowed_and_invalid(frame_at, poses) -> None:
    frame = frame_at(z=poses.rib_z)
    v = frame.validity
    assert v.in_contact and not v.valid
    assert v.visible_fraction == 0.0
    assert frame.lines.shadowed.all()
    rib_top = poses.rib_top_rest_depth - 0.002
    image = frame.image
    assert _peak(image, rib_top) > 200  # the bone surface is bright
    # Full acoustic shadow beneath it, where the intercostal frame shows lung and A-lines.
    dz = 0.070 / image.shape[0]
    below = image[int((rib_top + 0.003) / dz) :]
    assert below.mean() < 3.0
    assert frame_at().image[int((rib_top + 0.003) / dz) :].mean() > 3 * max(below.mean(), 1.0)


def test_across_the_ribs_two_shadows_and_the_pleura_between(frame_at, poses) -> None:
    frame = frame_at(rotation=poses.tilted("z", 90.0))
    v = frame.validity
    assert not v.valid
    assert 0.3 < v.visible_fraction < 0.7
    # The image's lateral axis now runs up the chest (TCP x = −z): the middle column is in
    # the intercostal space, the two ends are under ribs.
    shadowed = frame.lines.shadowed
    assert shadowed[:10].all() and shadowed[-10:].all() and not shadowed[60:68].any()
    dz = 0.070 / frame.image.shape[0]
    deep = frame.image[int(0.030 / dz) :]
    assert deep[:, :10].mean() < 3.0 < deep[:, 60:68].mean()


def test_tilted_past_the_tolerance_is_invalid(frame_at, poses) -> None:
    small = frame_at(rotation=poses.tilted("y", 5.0))
    assert small.validity.valid, small.validity.reason
    assert math.degrees(small.validity.tilt_rad) == pytest.approx(5.0, abs=0.5)
    large = frame_at(rotation=poses.tilted("y", 15.0))
    v = large.validity
    assert v.in_contact and v.visible_fraction >= 0.8  # the line is seen, but not horizontal
    assert not v.valid and "tilted" in v.reason
    assert abs(math.degrees(v.tilt_rad)) == pytest.approx(15.0, abs=1.0)
    # The other way round gives the opposite sign.
    other = frame_at(rotation=poses.tilted("y", -15.0))
    assert other.validity.tilt_rad * v.tilt_rad < 0 and not other.validity.valid


def test_out_of_plane_tilt_fades_the_pleura(frame_at, poses) -> None:
    straight = frame_at()
    leaning = frame_at(rotation=poses.tilted("x", 12.0))
    # Tilting about the image's lateral axis keeps the line horizontal but weakens its echo.
    assert abs(leaning.validity.tilt_rad) < math.radians(1.0)
    assert 0.5 < leaning.lines.pleura_echo.mean() < straight.lines.pleura_echo.mean()
    peak = lambda f: float(f.image[:, 40:88].max(axis=0).mean())  # noqa: E731
    assert peak(leaning) < peak(straight)
    # Past about 20° the specular echo is under half its normal value: not seen.
    far = frame_at(y=0.0, rotation=poses.tilted("x", 22.0), z=poses.intercostal_z - 0.004)
    assert far.validity.visible_fraction < 0.8 and not far.validity.valid


def test_no_contact_no_image(frame_at, simulator, poses) -> None:
    lifted = frame_at(indentation_m=-0.005, force_n=0.0)
    assert not lifted.validity.in_contact and not lifted.validity.valid
    assert lifted.validity.reason == "no contact"
    assert not lifted.image.any()  # all zero
    # A force reading against nothing (skin 10 mm away) is not contact either.
    assert not frame_at(indentation_m=-0.010, force_n=2.0).validity.in_contact
    # Touching within the 1 mm tolerance, without force, is contact.
    touching = frame_at(indentation_m=-0.0005, force_n=0.0)
    assert touching.validity.in_contact and touching.image.any()
    # Beyond the body's edge (no skin on any line): no contact.
    far = simulator.frame(np.array([0.95, 0.5, 0.40]), poses.quat(poses.normal), np.zeros(6))
    assert not far.validity.in_contact and not far.image.any()


def test_pressing_harder_compresses_the_tissue(frame_at, poses) -> None:
    light = frame_at(indentation_m=0.001, force_n=1.5)
    firm = frame_at(indentation_m=0.005, force_n=7.5)
    shift = float(np.median(light.lines.pleura_m - firm.lines.pleura_m))
    assert shift == pytest.approx(0.004, abs=3e-4)
    assert firm.validity.valid and light.validity.valid


def test_frames_are_reproducible_from_the_seed(scene, poses) -> None:
    from services.ultrasound.simulator import UltrasoundSimulator

    position = np.array([poses.skin_x + 0.002, 0.0, poses.intercostal_z])
    q, w = poses.quat(poses.normal), poses.pressing()
    a = UltrasoundSimulator(scene, seed=3).frame(position, q, w).image
    b = UltrasoundSimulator(scene, seed=3).frame(position, q, w).image
    c = UltrasoundSimulator(scene, seed=4).frame(position, q, w).image
    assert np.array_equal(a, b) and not np.array_equal(a, c)
