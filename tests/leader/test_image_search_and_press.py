"""The operator's image reading and pressing, alone: what it does with each kind of frame."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from services.leader.image_search import ImageSearch, judge
from services.leader.operator_profile import preset
from services.leader.press_to_force import SETTLE_TIMEOUT_S, PressToForce


def frame(visible=0.95, tilt=0.0, valid=False, contact=True):
    return SimpleNamespace(
        in_contact=contact, pleura_visible_fraction=visible, pleura_tilt_rad=tilt, valid=valid
    )


def test_frames_are_read_as_good_shadowed_tilted_or_no_contact():
    assert judge(frame(valid=True), 0.8, 0.1) == "good"
    assert judge(frame(contact=False, visible=0.0), 0.8, 0.1) == "no_contact"
    assert judge(frame(visible=0.2, tilt=0.3), 0.8, 0.1) == "shadowed"  # too little to judge
    assert judge(frame(visible=0.5, tilt=0.03), 0.8, 0.1) == "shadowed"
    assert judge(frame(visible=0.5, tilt=0.2), 0.8, 0.1) == "tilted"
    assert judge(frame(visible=0.9, tilt=0.2), 0.8, 0.1) == "tilted"


def drive(search, frames, seconds, t0=0.0):
    """Steps at 1 kHz, one frame every 40 ms from `frames(search)`; returns the outputs."""
    out = []
    for k in range(int(seconds * 1000)):
        t = t0 + k / 1000
        if k % 40 == 0:
            search.observe(frames(search), t)
        out.append((t, search.mode, *search.step(t, 0.001)))
    return out


def test_a_bad_image_is_acted_on_after_the_reaction_time_and_a_good_one_at_once():
    profile = preset("expert")
    search = ImageSearch(profile)
    out = drive(search, lambda s: frame(visible=0.1), 1.0)
    first_sweep = next(t for t, mode, *_ in out if mode == "sweep")
    assert first_sweep == pytest.approx(profile.reaction_s, abs=0.002)
    search.observe(frame(valid=True), 1.0)
    offset = search.offset_m
    assert search.step(1.0, 0.001) == (offset, 0.0, 0.0) and search.mode == "hold"


def test_shadowed_it_slides_then_turns_about_the_probe_axis_then_slides_again():
    profile = preset("expert")
    search = ImageSearch(profile)

    # the line shows best at +6 mm and a turn of −0.2 rad: the search must find both
    def seen(s):
        return frame(visible=0.7 - 20 * abs(s.offset_m - 0.006) - 0.5 * abs(s.turn_rad + 0.2))

    out = drive(
        search, seen, profile.reaction_s + profile.search_patience_s + profile.rotate_period_s + 1.0
    )
    modes = [m for _, m, *_ in out]
    assert modes.index("rotate") > modes.index("sweep")
    assert modes[-1] == "sweep"
    offsets = np.array([o for _, _, o, _, _ in out])
    turns = np.array([turn for *_, turn in out])
    assert offsets.max() > 0.008 and offsets.min() < -0.004
    assert turns.max() == pytest.approx(profile.rotate_amplitude_rad, abs=0.02)
    assert turns.min() == pytest.approx(-profile.rotate_amplitude_rad, abs=0.02)
    assert abs(turns[-1] + 0.2) < 0.05  # kept the best turn
    steps = np.abs(np.diff(offsets))
    assert steps.max() < 2 * np.pi * profile.sweep_amplitude_max_m / profile.sweep_period_s * 0.0011


@pytest.mark.parametrize("convention", [1.0, -1.0])
def test_a_tilted_line_is_rocked_level_whatever_the_images_sign(convention):
    search = ImageSearch(preset("expert"))
    out = drive(search, lambda s: frame(tilt=0.2 + convention * s.angle_rad), 12.0)
    assert "tilt" in [m for _, m, *_ in out]
    assert abs(0.2 + convention * search.angle_rad) < 0.02
    assert search.tilt_sign == convention


def test_pressing_descends_freely_then_regulates_to_the_target_force():
    profile = preset("expert")
    press = PressToForce(profile, start_depth_m=-0.01)
    press.step(0.0, 0.0, 0.1)
    assert press.depth_m == pytest.approx(-0.01 + 0.1 * profile.descend_speed_m_s)
    skin_at, stiffness, t = 0.002, 300.0, 0.0
    for _ in range(5000):
        force = stiffness * max(0.0, press.depth_m - skin_at)
        press.step(force, t, 0.001)
        t += 0.001
    assert force == pytest.approx(profile.target_force_n, abs=0.05)
    felt_at = skin_at + profile.contact_threshold_n / stiffness
    assert press.settled and press.contact_depth_m == pytest.approx(felt_at, abs=2e-5)


def test_the_press_is_bounded_past_first_contact_and_settles_on_a_timeout():
    profile = preset("naive")
    press = PressToForce(profile, start_depth_m=0.0)
    press.step(0.0, 0.0, 1.0)  # deep, free descent up to the limit
    assert press.depth_m == pytest.approx(profile.descend_speed_m_s)
    t = 1.0
    for _ in range(int((SETTLE_TIMEOUT_S + 0.1) * 1000)):
        press.step(1.0, t, 0.001)  # a weak force that never reaches the target
        t += 0.001
    assert press.depth_m <= press.contact_depth_m + profile.max_press_depth_m + 1e-12
    assert press.settled
