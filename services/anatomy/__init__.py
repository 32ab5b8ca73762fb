"""anatomy: RGB-D captures → patient model (skin, rib tubes, exam points) in the robot base frame.

capture/     captures on disk, depth to points, segmentation, the ICP merge, the scan
fit/         the body-model interface, Anny behind it, the staged fit, the whole pipeline
ribs/        thorax frame, rib cage, projection to the skin, tubes, exam points, the wire model
synthetic/   ground-truth subjects, virtual cameras, the default patient, test anatomy
service/     the anatomy site on Zenoh, its fit queryable, models on disk, offline commands

Entry points: `fit.fit_pipeline.fit_anatomy(captures, subject_id)`, `service.commands.synth /
fit / show` (offline), `synthetic.default_patient.default_subject()`.
"""
