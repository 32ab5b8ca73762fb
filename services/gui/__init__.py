"""The operator's web GUI (viser): the fitted model, the probe, the fixtures, the images.

Pure modules turn messages into scene and panel descriptions (`anatomy_scene`, `probe_scene`,
`exam_progress`, `panel_text`, `top_down`); `feed` is the Zenoh edge (newest samples only)
and `app` the viser edge that draws the descriptions at display rate.
"""
