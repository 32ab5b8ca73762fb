"""The trial design: counts, pairing by seed, condition order, patient seeds."""

from __future__ import annotations

from collections import Counter

import pytest

from services.study.design import StudyDesign, patient_names, patient_seed


def test_trials_are_patients_x_profiles_x_seeds_x_conditions_paired_by_seed():
    design = StudyDesign(patients=patient_names(3), profiles=("naive", "expert"), seeds=(1, 2))
    trials = design.trials()
    assert len(trials) == 3 * 2 * 2 * 2
    assert len({t.trial_id for t in trials}) == len(trials)
    pairs = Counter(t.pair_id for t in trials)
    assert len(pairs) == 12 and set(pairs.values()) == {2}
    for pair in pairs:
        members = [t for t in trials if t.pair_id == pair]
        assert {t.condition for t in members} == {"baseline", "vf"}
        assert len({(t.patient, t.profile, t.seed) for t in members}) == 1
    assert {t.vf for t in trials if t.condition == "vf"} == {"on"}
    assert {t.vf for t in trials if t.condition == "baseline"} == {"off"}


def test_condition_order_alternates_between_pairs():
    trials = StudyDesign(patients=patient_names(2)).trials()
    assert [t.condition for t in trials] == ["baseline", "vf", "vf", "baseline"]


def test_patients_are_named_and_seeded_by_number():
    assert patient_names(3) == ("study-p1", "study-p2", "study-p3")
    assert patient_seed("study-p6") == 6
    with pytest.raises(ValueError):
        patient_names(0)


def test_bad_designs_are_refused():
    with pytest.raises(ValueError):
        StudyDesign(patients=("p",), conditions=("vf", "placebo"))
    with pytest.raises(ValueError):
        StudyDesign(patients=("p",), seeds=(1, 1))
