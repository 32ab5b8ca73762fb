"""Shared test fixtures: free loopback ports, pairs of sites on one Zenoh network, the default
patient; and a check that a test run writes nothing into the repository."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
from pleura_testing import REPO, free_port

os.environ.setdefault("PLEURA_VALIDATE_SEND", "1")
# Offscreen rendering on a machine without a display: chosen before anything imports MuJoCo's
# GL backend (an earlier test importing it with another choice makes rendering fail).
os.environ.setdefault("MUJOCO_GL", "osmesa")


@pytest.fixture
def port() -> int:
    return free_port()


@pytest.fixture
def hub_and_peer(port: int):
    """TransportOptions for a listening hub and a peer that connects to it."""
    from services.site.zenoh_config import TransportOptions

    hub = TransportOptions(listen=[f"tcp/127.0.0.1:{port}"])
    peer = TransportOptions(connect=[f"tcp/127.0.0.1:{port}"], listen=["tcp/127.0.0.1:0"])
    return hub, peer


@pytest.fixture(scope="session")
def default_patient_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A root with the default patient in ROOT/subjects/default (ground truth and captures),
    synthesised once per test session under a temporary directory, as the demo makes it.
    The tests that need it share it (`--subjects-root ROOT`, `--out ROOT`); what they add to
    it (a study's fitted model) stays there for the session."""
    from services.demo.default_patient import default_patient

    root = tmp_path_factory.mktemp("patients")
    default_patient(root)
    return root


# -- the repository stays as it was ------------------------------------------------------
CACHES = {
    ".pytest_cache", "__pycache__", ".import_linter_cache", ".grimp_cache", ".hypothesis",
    ".ruff_cache",
}  # fmt: skip
"""What a test run may leave in the repository: caches."""


def repository_entries() -> set[str] | None:
    """The repository's untracked and ignored files, one by one (`git status`), less the
    caches and the virtual environment; None where git cannot say. (Changes to tracked
    files are left out: those are someone's edits while the tests run.)"""
    argv = [
        "git", "-C", str(REPO), "status", "--porcelain", "--ignored", "--untracked-files=all",
        "-z", "--", ".", ":(exclude).venv", ":(exclude,glob)**/__pycache__/**",
    ]  # fmt: skip
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    if done.returncode != 0:
        return None
    entries = set()
    for entry in done.stdout.split("\0"):
        parts = Path(entry[3:]).parts
        if entry[:2] not in ("??", "!!"):
            continue
        if not any(p in CACHES or p.endswith(".egg-info") for p in parts):
            entries.add(entry)
    return entries


def pytest_sessionstart(session: pytest.Session) -> None:
    session.config.stash[_BEFORE] = repository_entries()


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Fail a run that wrote into the repository: tests write under temporary directories."""
    before = session.config.stash.get(_BEFORE, None)
    after = repository_entries()
    if before is None or after is None:
        return
    new = sorted(after - before)
    if new:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        lines = "\n".join(f"  {entry}" for entry in new)
        message = f"\nthe tests wrote into the repository (write under tmp_path):\n{lines}"
        if reporter is not None:
            reporter.write_line(message, red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


_BEFORE = pytest.StashKey[set[str] | None]()
