# SPDX-License-Identifier: Apache-2.0
"""The suite's layers: which tests get ``ros`` from their syntax tree, what ``bash scripts/test
--fast`` selects, and that CI fails a run that collected nothing (pytest's exit 5)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from suite_markers import ros_names

ROOT = Path(__file__).resolve().parents[1]

MODULE = """
from domains import domain
DOMAIN_ID = domain(44)
PORT = 8765

def child(path):
    return run(path, env=env(DOMAIN_ID))

@pytest.fixture
def node(tmp_path):
    return start(domain(3), tmp_path)

def test_uses_the_constant_through_a_helper(tmp_path):
    child(tmp_path)

def test_uses_a_fixture_that_starts_a_node(node):
    assert node

@pytest.mark.parametrize("domain_id", [domain(5)])
def test_gets_its_domain_as_a_parameter(domain_id): ...

def test_pure(tmp_path):
    assert PORT
"""


def test_ros_is_given_to_what_reaches_a_domain(tmp_path):
    path = tmp_path / "test_example.py"
    path.write_text(MODULE)
    names = ros_names(path)
    assert {
        "test_uses_the_constant_through_a_helper",
        "test_uses_a_fixture_that_starts_a_node",
        "test_gets_its_domain_as_a_parameter",
    } <= names
    assert "test_pure" not in names and "PORT" not in names


def _collected(*args: str) -> set[str]:
    done = subprocess.run(
        ["bash", "scripts/test", *args, "--collect-only"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return {line.split("::")[1].split("[")[0] for line in done.stdout.splitlines() if "::" in line}


@pytest.mark.slow
def test_fast_leaves_out_ros_and_slow_tests():
    target = "test/stress/test_stress.py"
    every = _collected(target)
    fast = _collected("--fast", target)
    assert "test_quick_suite_runs_every_experiment_and_passes_what_is_not_a_known_defect" in every
    assert fast == every - {
        "test_quick_suite_runs_every_experiment_and_passes_what_is_not_a_known_defect"
    }
    assert "test_bad_arguments_exit_2" in fast


@pytest.mark.slow
def test_ci_fails_a_run_that_collected_nothing():
    done = subprocess.run(
        ["bash", ".ci/run", "test/test_units.py", "-k", "no_test_is_named_so"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 1 and "collected no test (exit 5)" in done.stderr, done.stderr
