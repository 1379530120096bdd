# SPDX-License-Identifier: Apache-2.0
"""The lint test ROS Python packages carry (ament's test_flake8.py), with ruff and the rules in
ruff.toml, over the package, the launch file, the tests, the examples and the docs generator."""

from __future__ import annotations

import shutil
import subprocess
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
    done = subprocess.run([_ruff(), "check", "--no-cache", "--output-format", "concise",
                           "ballscrew_ros", "launch", "test", "examples", "docs/gen"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"ruff found problems:\n{done.stdout}{done.stderr}"
