"""services/vf reads and writes no files: arrays in, arrays out.

The import contract in pyproject.toml forbids vf the file modules (pathlib, os, io, ...);
this scan also catches what needs no import: `open(...)` and numpy's own file functions
(np.save, np.load, np.memmap, ndarray.tofile, ...). Files are a site's business (the
follower's are in services/follower/site/geometry_files.py).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

VF = Path(__file__).resolve().parents[2] / "services" / "vf"

FILE_CALLS = {"open"}
FILE_ATTRIBUTES = {
    "save", "savez", "savez_compressed", "load", "memmap", "open_memmap", "fromfile",
    "tofile", "loadtxt", "savetxt", "genfromtxt", "read_bytes", "write_bytes", "read_text",
    "write_text",
}  # fmt: skip
FILE_KEYWORDS = {"mmap_mode"}
FILE_MODULES = {"pathlib", "os", "io", "tempfile", "shutil", "mmap", "pickle", "glob"}


def file_io(source: str) -> list[str]:
    """What in `source` reads or writes files, as 'line: what'."""
    found = []
    for node in ast.walk(ast.parse(source)):
        what = None
        if isinstance(node, ast.Call):
            f = node.func
            if isinstance(f, ast.Name) and f.id in FILE_CALLS:
                what = f"{f.id}()"
            elif isinstance(f, ast.Attribute) and f.attr in FILE_ATTRIBUTES:
                what = f".{f.attr}()"
            for k in node.keywords:
                if k.arg in FILE_KEYWORDS:
                    what = f"{k.arg}="
        elif isinstance(node, ast.Import):
            names = [a.name.split(".")[0] for a in node.names]
            what = next((f"import {n}" for n in names if n in FILE_MODULES), None)
        elif isinstance(node, ast.ImportFrom) and node.module:
            top = node.module.split(".")[0]
            what = f"from {top}" if top in FILE_MODULES else None
        if what:
            found.append(f"{node.lineno}: {what}")
    return found


def test_no_module_of_services_vf_touches_files():
    modules = sorted(VF.rglob("*.py"))
    assert len(modules) > 10  # the scan sees the package
    found = {m.name: file_io(m.read_text()) for m in modules}
    assert {name: hits for name, hits in found.items() if hits} == {}


@pytest.mark.parametrize(
    "source",
    [
        "import numpy as np\nnp.save('x.npy', a)\n",
        "import numpy as np\nb = np.load(p, mmap_mode='r')\n",
        "with open('x', 'wb') as f:\n    f.write(b'')\n",
        "a.tofile('x.bin')\n",
        "from pathlib import Path\n",
        "import os.path\n",
        "import numpy as np\nm = np.memmap('x', dtype=float)\n",
    ],
)
def test_the_scan_catches_file_io(source):
    assert file_io(source)
