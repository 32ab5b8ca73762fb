"""The GUI's colours (RGB 0–255), as the paper's figures use them."""

SKIN = (215, 160, 125)
RIB_TUBE = (250, 128, 114)  # salmon
EXAM_POINT = (60, 120, 255)
EXAM_POINT_CURRENT = (255, 200, 0)
EXAM_POINT_DONE = (40, 180, 80)
PROBE = (70, 70, 80)
REFERENCE_GHOST = (120, 200, 255)
CONSTRAINED = (255, 140, 0)
FORCE = (230, 40, 40)
CONE_AXES = ((230, 40, 40), (40, 180, 60), (40, 80, 230))  # x red, y green, z blue
