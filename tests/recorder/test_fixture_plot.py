"""The fixture-validation figure renders from arrays (a recorded run of the fixtures)."""

from __future__ import annotations

import numpy as np

from services.anatomy.synthetic.synthetic_anatomy import synthetic_model
from services.recorder.fixture_plot import plot_fixtures
from services.vf.virtual_fixtures import VirtualFixtures


def test_plot_of_a_run_across_a_rib(tmp_path):
    m = synthetic_model()
    vf = VirtualFixtures.from_model(m)
    cl = m.tubes[2].centre_line.astype(float)
    p0, p1 = cl[60] + [0, 0.0125, 0.004], cl[60] + [0, -0.0125, 0.004]  # across rib 3
    q_ref = (0.0, 0.96, 0.28, 0.0)  # probe down, tilted about z: outside the x cone
    vf.reset(tuple(p0), (0.0, 1.0, 0.0, 0.0))
    rows = []
    for i in range(800):
        ref = p0 + (p1 - p0) * min(i / 700, 1.0)
        r = vf.step(tuple(ref), q_ref, i * 1e-3)
        rows.append((i * 1e-3, *ref, *r.position, *q_ref, *r.orientation,
                     r.position_active, r.orientation_active))  # fmt: skip
    a = np.array(rows, dtype=float)
    assert a[:, 15].any() and a[:, 16].any()
    out = plot_fixtures(a[:, 0], a[:, 1:4], a[:, 4:7], a[:, 7:11], a[:, 11:15],
                        tmp_path / "fixtures.png", position_active=a[:, 15],
                        orientation_active=a[:, 16])  # fmt: skip
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
