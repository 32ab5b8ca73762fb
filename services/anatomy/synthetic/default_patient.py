"""The embedded default synthetic patient: one fixed subject and seed, so the demo, the
follower's scene and the anatomy service build the same ground truth deterministically."""

from __future__ import annotations

from services.anatomy.fit.anny_body_model import AnnyBodyModel, load_anny_body_model
from services.anatomy.synthetic.synthetic_subject import GroundTruthSubject, sample_subject

DEFAULT_SUBJECT_ID = "default"
DEFAULT_SEED = 7
"""Seeds both the subject and its virtual capture (`commands.synth`)."""


def default_subject(model: AnnyBodyModel | None = None) -> GroundTruthSubject:
    """The default patient's ground truth (skin, rib cage, tubes, exam points), base frame."""
    return sample_subject(model or load_anny_body_model(), DEFAULT_SUBJECT_ID, DEFAULT_SEED)
