"""Shared anatomy fixtures: one Anny model, one synthetic subject, its captures and one fit
per test session (Anny is slow to build; the machine has two shared cores)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

TEST_SEED = 3
TEST_FIT_SCALE = 0.6
"""Iteration scale of the session's fit: enough for every stage to make progress."""


@pytest.fixture(scope="session")
def body_model():
    torch.set_num_threads(2)
    from services.anatomy.fit.anny_body_model import load_anny_body_model

    return load_anny_body_model()


@pytest.fixture(scope="session")
def subject(body_model):
    from services.anatomy.synthetic.synthetic_subject import sample_subject

    return sample_subject(body_model, "test", TEST_SEED)


@pytest.fixture(scope="session")
def capture(subject):
    from services.anatomy.synthetic.virtual_capture import capture_subject

    return capture_subject(subject.skin_vertices, subject.skin_faces, TEST_SEED)


@pytest.fixture(scope="session")
def scan(capture):
    from services.anatomy.capture.scan_preparation import prepare_scan

    return prepare_scan(capture.captures)


@pytest.fixture(scope="session")
def fitted(body_model, capture):
    from services.anatomy.fit.body_fit import FitConfig
    from services.anatomy.fit.fit_pipeline import fit_anatomy

    return fit_anatomy(
        capture.captures,
        "test",
        body_model,
        FitConfig(iteration_scale=TEST_FIT_SCALE, progress=False),
    )


@pytest.fixture(scope="session")
def rng():
    return np.random.default_rng(0)
