"""Model-error knobs applied to a fitted AnatomyModel before it is served. Pure: no I/O.

- `rib_offset_mm`: the rib layer (tubes, centre lines, exam points) shifted along the body's
  long axis (+z of the base frame, cranial) by X mm, the skin left as fitted: a rib cage
  placed one way or the other inside a correct skin, as a registration error would.
- `tube_lambda`: the tubes' cross-sections rescaled about their centre lines by λ'/λ (the
  tubes are ellipses of full axes λ d̄ and ⅔ λ d̄ centred on the centre line, so this equals
  rebuilding them with λ'), the paper's trade-off between how much the fixtures forbid and
  how much freedom the operator keeps.
"""

from __future__ import annotations

import numpy as np

from schemas.anatomy_model import AnatomyModel

LONG_AXIS = np.array([0.0, 0.0, 1.0])


def offset_ribs(model: AnatomyModel, offset_mm: float) -> AnatomyModel:
    shift = LONG_AXIS * offset_mm / 1000.0
    tubes = [
        t.model_copy(
            update={
                "vertices": np.asarray(t.vertices) + shift,
                "centre_line": np.asarray(t.centre_line) + shift,
            }
        )
        for t in model.tubes
    ]
    points = [
        p.model_copy(update={"position": tuple(float(v) for v in np.asarray(p.position) + shift)})
        for p in model.exam_points
    ]
    return model.model_copy(update={"tubes": tubes, "exam_points": points})


def rescale_tubes(model: AnatomyModel, lam: float, fitted_lam: float) -> AnatomyModel:
    if lam <= 0 or fitted_lam <= 0:
        raise ValueError("λ must be positive")
    k = lam / fitted_lam
    tubes = []
    for t in model.tubes:
        v, c = np.asarray(t.vertices, float), np.asarray(t.centre_line, float)
        nearest = np.argmin(((v[:, None, :] - c[None, :, :]) ** 2).sum(-1), axis=1)
        centre = c[nearest]
        tubes.append(
            t.model_copy(
                update={
                    "vertices": centre + k * (v - centre),
                    "major_axis_m": t.major_axis_m * k,
                    "minor_axis_m": t.minor_axis_m * k,
                }
            )
        )
    return model.model_copy(update={"tubes": tubes})


def apply_model_error(
    model: AnatomyModel, rib_offset_mm: float = 0.0, lam: float | None = None
) -> AnatomyModel:
    """The served model: `model` with the knobs applied and a model id that says so."""
    if not rib_offset_mm and lam is None:
        return model
    out = model
    tags = []
    if rib_offset_mm:
        out = offset_ribs(out, rib_offset_mm)
        tags.append(f"rib{rib_offset_mm:+g}mm")
    if lam is not None:
        fitted = float(model.parameters.get("tube_lambda", 3.0))
        out = rescale_tubes(out, lam, fitted)
        tags.append(f"lambda{lam:g}")
    parameters = {**model.parameters, "model_error": "+".join(tags)}
    if lam is not None:
        parameters["tube_lambda"] = lam
    return out.model_copy(
        update={"model_id": f"{model.model_id}-{'-'.join(tags)}", "parameters": parameters}
    )
