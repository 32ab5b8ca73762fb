"""anatomy: RGB-D captures → patient model (skin, rib tubes, exam points) in the robot base frame.

Entry points: `fit_pipeline.fit_anatomy(captures, subject_id)` (service), `commands.synth /
fit / show` (offline), `default_patient.default_subject()` (the embedded ground truth for the
follower's scene). See README.md.
"""
