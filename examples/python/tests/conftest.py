"""Shared fixtures: the repository, the `hinged-quad` command line (built if missing)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def cli() -> Path:
    """The `hinged-quad` binary: $HINGED_QUAD_CLI, or the repository's release build
    (built with cargo when it is not there)."""
    given = os.environ.get("HINGED_QUAD_CLI")
    if given:
        return Path(given)
    binary = REPO / "target" / "release" / "hinged-quad"
    if not binary.exists():
        cargo = shutil.which("cargo")
        assert cargo, "cargo is needed to build the hinged-quad command line"
        subprocess.run([cargo, "build", "--release", "--bin", "hinged-quad"], cwd=REPO, check=True)
    return binary
