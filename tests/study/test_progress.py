"""The study's progress line after each trial."""

from services.study.study_run import progress


def test_the_time_to_go_comes_from_the_mean_trial_so_far():
    assert progress(7, 24, 28 * 60) == "7/24 trials done, 28 min so far, about 68 min to go"
    assert progress(24, 24, 100 * 60) == "24/24 trials done, 100 min so far"
