"""The three-tier contract in pyproject.toml holds, and it does catch a broken layer.

Each test lints a copy of the source tree (under a temporary directory), so the files it
plants there to break a layer never touch the repository.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    """A copy of the packages and the contract, to break on purpose."""
    root = tmp_path_factory.mktemp("tree")
    for package in ("schemas", "services"):
        skip = shutil.ignore_patterns("__pycache__")
        shutil.copytree(REPO / package, root / package, ignore=skip)
    shutil.copy(REPO / "pyproject.toml", root / "pyproject.toml")
    return root


def lint(root: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache"],
        cwd=root,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=120,
    )


def planted(root: Path, module: str, source: str):
    """A module planted in the copy for one check, removed after it."""
    path = root.joinpath(*module.split(".")).with_suffix(".py")
    path.write_text(source)
    return path


def test_the_contract_holds_on_the_tree_as_it_is(tree):
    result = lint(tree)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "4 kept, 0 broken" in result.stdout


@pytest.mark.parametrize(
    ("module", "source", "says"),
    [
        # a site importing another site
        ("services.leader.planted", "import services.follower.site\n",
         "services.leader is not allowed to import services.follower.site"),
        # a pure library importing the transport
        ("services.vf.planted", "import services.site.qos\n",
         "services.vf is not allowed to import services.site"),
        # the fixtures touching files
        ("services.vf.planted", "from pathlib import Path\n",
         "services.vf is not allowed to import pathlib"),
        # a pure library drawing
        ("services.exam.planted", "import matplotlib\n",
         "services.exam is not allowed to import matplotlib"),
        # a site importing an application
        ("services.recorder.planted", "import services.demo.exam_demo\n",
         "services.recorder is not allowed to import services.demo"),
        # a circle between two modules of one package
        ("services.geometry.planted", "import services.geometry.planted_back\n",
         "No cycles are allowed in services.geometry"),
    ],
)  # fmt: skip
def test_breaking_a_layer_fails_the_lint(tree, module, source, says):
    paths = [planted(tree, module, source)]
    if module == "services.geometry.planted":
        paths.append(planted(tree, "services.geometry.planted_back", f"import {module}\n"))
    try:
        result = lint(tree)
    finally:
        for path in paths:
            path.unlink()
    assert result.returncode != 0
    assert says in result.stdout, result.stdout
