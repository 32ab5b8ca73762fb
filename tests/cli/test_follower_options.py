"""`pleura follower --vf-params`: the paper's VFParams with a file's fields changed."""

from __future__ import annotations

import json

import pytest

from services.cli.follower import vf_params
from services.vf.params import VFParams


def test_a_params_file_changes_only_its_fields(tmp_path):
    path = tmp_path / "vf.json"
    path.write_text(json.dumps({"cue_amplitude_n": 0.6, "cue_frequency_hz": 120.0}))
    params = vf_params(path)
    assert (params.cue_amplitude_n, params.cue_frequency_hz) == (0.6, 120.0)
    assert params.cue_torque_gain == VFParams().cue_torque_gain
    assert vf_params(None) == VFParams()


def test_an_unknown_field_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "vf.json"
    path.write_text(json.dumps({"cue_amplitude": 0.6}))
    with pytest.raises(ValueError, match=r"vf\.json.*cue_amplitude"):
        vf_params(path)
