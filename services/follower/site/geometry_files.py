"""The follower's fixture geometry on disk: one .npy per array, memory-mapped by the loop.

`services.vf` takes arrays in and gives arrays out (`FixtureGeometry.arrays` /
`from_arrays`); the files are this site's business. The fixture slot builds a new model's
geometry in a worker process; shipping its arrays back through the pool's pipe would make
the loop's process unpickle (copy) them all at once, tens to hundreds of MB for a finely
tessellated model, and stall a 1 kHz cycle. Written here instead, under /dev/shm when there
is one, the arrays are mapped, not read: a 100 MB geometry loads in milliseconds and pages in
as the fixtures touch it, so the loop takes a new model without a missed cycle.

`GeometryFiles` is the slot's transfer (`FixtureSlot(transfer=GeometryFiles())`): it hands
the worker a fresh directory per model, maps what the worker wrote and removes the
directories when the slot closes (the mappings stay valid after the unlink).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from schemas import AnatomyModel, decode
from services.vf import FixtureGeometry, VFParams


def write_geometry(geometry: FixtureGeometry, directory: str | Path) -> None:
    """One .npy per array of `geometry.arrays()`, so a reader can map instead of copy."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    for name, array in geometry.arrays().items():
        np.save(directory / f"{name}.npy", array, allow_pickle=False)


def read_geometry(directory: str | Path, mmap: bool = True) -> FixtureGeometry:
    """What `write_geometry` wrote. With `mmap` the arrays are mapped, not read."""
    directory = Path(directory)
    mode = "c" if mmap else None
    # np.asarray: a plain ndarray view of the mapping; indexing a np.memmap builds a memmap
    # object each time, a measured few per cent of a follower cycle. Mapped copy-on-write
    # ("c", nothing is ever written) so the arrays are writable: to the compiled kernels a
    # read-only array is another type, compiled at its first cycle.
    arrays = {
        path.stem: np.asarray(np.load(path, mmap_mode=mode, allow_pickle=False))
        for path in directory.glob("*.npy")
    }
    return FixtureGeometry.from_arrays(arrays)


def build_geometry_files(model_payload: bytes, params: VFParams, directory: str) -> str:
    """Worker-process side: decode the model, build its fixture geometry, write its arrays
    (the loop's process maps them: nothing large crosses a pipe)."""
    model = decode(model_payload, AnatomyModel)
    geometry = FixtureGeometry.build(model, params)  # type: ignore[arg-type]
    write_geometry(geometry, directory)
    return directory


def _scratch_root() -> str | None:
    shm = "/dev/shm"
    return shm if os.path.isdir(shm) and os.access(shm, os.W_OK) else None


class GeometryFiles:
    """The fixture slot's transfer through memory-mapped files (see the module docstring)."""

    build = staticmethod(build_geometry_files)
    """Runs in the worker process (picklable: a module-level function)."""

    def __init__(self, root: str | None = None) -> None:
        self.root = root if root is not None else _scratch_root()
        self._directories: list[str] = []

    def destination(self, digest: str) -> str:
        """A fresh directory for one model's geometry (the worker writes into it)."""
        directory = tempfile.mkdtemp(prefix=f"pleura-vf-{digest[:12]}-", dir=self.root)
        self._directories.append(directory)
        return directory

    def receive(self, built: str) -> FixtureGeometry:
        return read_geometry(built, mmap=True)

    def close(self) -> None:
        for directory in self._directories:  # the mappings stay valid after the unlink
            shutil.rmtree(directory, ignore_errors=True)
        self._directories.clear()
