"""The exam's four points by name, and the short forms the CLI accepts (R2, R4, L2, L4).

The paper's points: the 2nd and 4th intercostal spaces on the mid-clavicular line, both
sides. The anatomy's fit locates them on each patient (anatomy/ribs/exam_points.py).
"""

from __future__ import annotations

EXAM_SPACES: tuple[tuple[str, int], ...] = (("right", 2), ("right", 4), ("left", 2), ("left", 4))
"""(side, intercostal space) of each point, in the exam's order."""


def exam_point_name(side: str, space: int) -> str:
    return f"{side}_ics{space}_mcl"


EXAM_POINTS: tuple[str, ...] = tuple(exam_point_name(side, space) for side, space in EXAM_SPACES)
SHORT_NAMES = {
    f"{side[0].upper()}{space}": exam_point_name(side, space) for side, space in EXAM_SPACES
}


def parse_points(text: str) -> tuple[str, ...]:
    """ "all", a count ("2": the first two), or names/short names separated by commas."""
    text = text.strip()
    if text == "all":
        return EXAM_POINTS
    if text.isdigit():
        n = int(text)
        if not 1 <= n <= len(EXAM_POINTS):
            raise ValueError(f"--points {text}: between 1 and {len(EXAM_POINTS)} points")
        return EXAM_POINTS[:n]
    points = []
    for part in (p.strip() for p in text.split(",")):
        name = SHORT_NAMES.get(part.upper(), part)
        if name not in EXAM_POINTS:
            raise ValueError(
                f"--points: unknown point {part!r}; use all, a count, or names among "
                f"{', '.join(SHORT_NAMES)} / {', '.join(EXAM_POINTS)}"
            )
        points.append(name)
    if len(set(points)) != len(points):
        raise ValueError(f"--points {text}: a point is named twice")
    return tuple(points)
