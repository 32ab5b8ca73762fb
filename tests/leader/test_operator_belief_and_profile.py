"""Beliefs: seeded, per operator and point, never the truth, sized by the condition.
Profiles: presets, JSON."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from schemas import ExamPoint
from services.leader.operator_belief import OperatorBelief, ground_truth_points
from services.leader.operator_profile import (
    BeliefError,
    OperatorProfile,
    load_profile,
    preset,
)

NAMES = ("right_ics2_mcl", "right_ics4_mcl", "left_ics2_mcl", "left_ics4_mcl")


def truth() -> dict:
    n = np.array([0.8, -0.15, -0.58]) / np.linalg.norm([0.8, -0.15, -0.58])
    return {name: (np.array([0.95, 0.1 - 0.06 * i, 0.35]), n) for i, name in enumerate(NAMES)}


def model_point(name: str, position: np.ndarray, normal: np.ndarray) -> ExamPoint:
    rib = np.cross(normal, [0.0, 0.0, 1.0])
    return ExamPoint(
        name=name,
        side="right" if name.startswith("right") else "left",
        intercostal_space=2 if "ics2" in name else 4,
        position=tuple(position),
        normal=tuple(normal),
        rib_direction=tuple(rib / np.linalg.norm(rib)),
    )


def tangential_errors(belief, source) -> np.ndarray:
    out = []
    for name, (p, n) in source.items():
        d = belief[name].position - p
        out.append(d - (d @ n) * n)
    return np.array(out)


def test_the_same_seed_gives_the_same_belief_and_another_seed_another():
    profile = preset("expert")
    a = OperatorBelief.baseline(truth(), profile, seed=5)
    b = OperatorBelief.baseline(truth(), profile, seed=5)
    c = OperatorBelief.baseline(truth(), profile, seed=6)
    for name in NAMES:
        np.testing.assert_array_equal(a[name].position, b[name].position)
        assert not np.allclose(a[name].position, c[name].position)


def test_a_point_is_misjudged_the_same_way_whatever_else_is_in_the_list():
    profile = preset("naive")
    all_points = OperatorBelief.baseline(truth(), profile, seed=2)
    one = OperatorBelief.baseline({NAMES[2]: truth()[NAMES[2]]}, profile, seed=2)
    np.testing.assert_array_equal(all_points[NAMES[2]].position, one[NAMES[2]].position)


@pytest.mark.parametrize("name", ["expert", "naive"])
def test_baseline_errors_have_the_profile_sigma(name):
    profile = preset(name)
    errors = np.vstack(
        [
            tangential_errors(OperatorBelief.baseline(truth(), profile, seed=s), truth())
            for s in range(300)
        ]
    )
    per_axis = np.sqrt((errors**2).sum(axis=1).mean() / 2.0)
    assert per_axis == pytest.approx(profile.baseline_error.position_sigma_m, rel=0.1)


def test_the_belief_is_never_the_truth_even_with_zero_sigma():
    zero = BeliefError(0.0, 0.0, 0.0, 0.0)
    profile = dataclasses.replace(preset("expert"), baseline_error=zero, anatomy_error=zero)
    belief = OperatorBelief.baseline(truth(), profile, seed=0)
    for name, (p, _) in truth().items():
        assert np.linalg.norm(belief[name].position - p) == pytest.approx(
            profile.min_belief_error_m
        )
    for s in range(50):
        b = OperatorBelief.baseline(truth(), preset("expert"), seed=s)
        for name, (p, _) in truth().items():
            assert np.linalg.norm(b[name].position - p) >= profile.min_belief_error_m - 1e-12


def test_the_anatomy_view_aims_at_the_model_points_with_a_smaller_error():
    profile = preset("naive")
    model_offset = np.array([0.0, 0.004, -0.003])  # the fit's own error
    points = [model_point(name, p + model_offset, n) for name, (p, n) in truth().items()]
    model = {e.name: (np.array(e.position), np.array(e.normal)) for e in points}
    base, view = [], []
    for s in range(200):
        view.append(tangential_errors(OperatorBelief.anatomy_view(points, profile, seed=s), model))
        base.append(tangential_errors(OperatorBelief.baseline(truth(), profile, seed=s), truth()))
    view_rms = np.sqrt((np.vstack(view) ** 2).sum(axis=1).mean() / 2.0)
    base_rms = np.sqrt((np.vstack(base) ** 2).sum(axis=1).mean() / 2.0)
    assert view_rms == pytest.approx(profile.anatomy_error.position_sigma_m, rel=0.15)
    assert view_rms < base_rms / 2
    belief = OperatorBelief.anatomy_view(points, profile, seed=0)
    assert belief.condition == "anatomy"
    for e in points:
        b = belief[e.name]
        assert abs(b.rib_direction @ b.inward_normal) < 1e-12
        assert np.linalg.norm(b.across_ribs) == pytest.approx(1.0)
        assert b.rib_direction @ np.array(e.rib_direction) > 0.9


def test_ground_truth_points_come_from_the_archive_keys():
    arrays = {"skin_vertices": np.zeros((3, 3))}
    for name, (p, n) in truth().items():
        arrays[f"exam_{name}_position"] = p
        arrays[f"exam_{name}_inward_normal"] = n
    points = ground_truth_points(arrays)
    assert sorted(points) == sorted(NAMES)
    np.testing.assert_array_equal(points[NAMES[0]][0], truth()[NAMES[0]][0])


def test_presets_differ_as_their_reasons_say():
    expert, naive = preset("expert"), preset("naive")
    assert naive.hand.stiffness_n_per_m > expert.hand.stiffness_n_per_m
    assert naive.tremor_rms_m > expert.tremor_rms_m
    assert naive.baseline_error.position_sigma_m > expert.baseline_error.position_sigma_m
    for p in (expert, naive):
        assert p.anatomy_error.position_sigma_m < p.baseline_error.position_sigma_m
        assert 4.0 <= p.target_force_n <= 6.0
        assert 8.0 <= p.tremor_band_hz[0] < p.tremor_band_hz[1] <= 12.0
    with pytest.raises(ValueError):
        preset("surgeon")


def test_profiles_load_from_json_over_a_preset(tmp_path):
    naive = preset("naive")
    assert OperatorProfile.from_json(naive.to_json()) == naive
    path = tmp_path / "p.json"
    path.write_text(
        json.dumps(
            {
                "base": "naive",
                "name": "tired",
                "target_force_n": 3.5,
                "hand": {"stiffness_n_per_m": 500.0},
                "tremor_band_hz": [9, 11],
            }
        )
    )
    tired = load_profile(path)
    assert (tired.name, tired.target_force_n, tired.tremor_band_hz) == ("tired", 3.5, (9.0, 11.0))
    assert tired.hand.stiffness_n_per_m == 500.0 and tired.hand.mass_kg == naive.hand.mass_kg
    assert tired.drift_std_m == naive.drift_std_m
    assert load_profile("expert") == preset("expert")
    with pytest.raises(ValueError, match="unknown"):
        OperatorProfile.from_dict({"skill": 3})
