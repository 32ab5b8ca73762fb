"""Compile every numba kernel of pleura into numba's on-disk cache: `python -m services.kernels`.

The 1 kHz paths (virtual fixtures, follower cycle) run compiled kernels. A cold compile of
them takes seconds; `make` runs this once after installing, so a site (or a test's site
process) loads them from the cache in a fraction of a second instead of compiling at start.
Each site still warms its kernels up before its loop starts.
"""

from __future__ import annotations

import importlib
import time

KERNEL_MODULES = ("services.geometry.so3_kernel", "services.vf", "services.follower.control")
"""Modules with a `warm_up()` that calls each of their kernels once."""


def warm_up_all() -> float:
    """Compile or load every kernel; returns the seconds it took."""
    t0 = time.perf_counter()
    for name in KERNEL_MODULES:
        importlib.import_module(name).warm_up()
    return time.perf_counter() - t0


if __name__ == "__main__":
    print(f"numba kernels ready in {warm_up_all():.1f} s")
