# SPDX-License-Identifier: Apache-2.0
"""The lint test ROS Python packages carry (ament's test_flake8.py), with ruff and the rules in
ruff.toml, over the package, the launch file, the tests, the examples and the docs generator."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _ruff() -> str:
    try:
        from ruff.__main__ import find_ruff_bin  # the ruff wheel

        return find_ruff_bin()
    except (ImportError, FileNotFoundError):
        exe = shutil.which("ruff")
        if exe is None:
            pytest.skip("ruff is not installed (it is in requirements-test.txt)")
        return exe


@pytest.mark.linter
def test_ruff():
    done = subprocess.run(
        [
            _ruff(),
            "check",
            "--no-cache",
            "--output-format",
            "concise",
            "ballscrew_ros",
            "launch",
            "test",
            "examples",
            "docs/gen",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, f"ruff found problems:\n{done.stdout}{done.stderr}"


@pytest.mark.linter
@pytest.mark.slow
def test_mypy():
    """mypy, strict on the modules setup.cfg's [mypy] `files` names (the pure core first)."""
    pytest.importorskip("mypy", reason="mypy is not installed (it is in requirements-test.txt)")
    done = subprocess.run(
        [sys.executable, "-m", "mypy", "--config-file", "setup.cfg"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, f"mypy found problems:\n{done.stdout}{done.stderr}"
