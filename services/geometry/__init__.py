"""One home for rotations and poses: the SO(3) type every service uses."""
