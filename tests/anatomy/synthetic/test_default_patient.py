"""The embedded default patient is the same subject every time it is made."""

from __future__ import annotations

import numpy as np


def test_default_patient_is_deterministic(body_model):
    from services.anatomy.synthetic.default_patient import default_subject

    a = default_subject(body_model)
    b = default_subject(body_model)
    assert np.array_equal(a.skin_vertices, b.skin_vertices)
    assert a.spec == b.spec
