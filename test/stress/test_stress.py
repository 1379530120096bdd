# SPDX-License-Identifier: Apache-2.0
"""The stress suite's quick variant (`python -m ballscrew_ros.stress --all --quick`) run end to
end (domains 90–97): every experiment ran and reported, the last line is the JSON summary, and
every criterion passes except those tied to a defect of issue 16 that is still open on this
branch (KNOWN_OPEN) or to the machine's load; drop a tag from KNOWN_OPEN once it is fixed."""

from __future__ import annotations

import json
import subprocess
import sys

from ballscrew_ros.ros.environment import local_ros_env
from ballscrew_ros.stress.__main__ import EXPERIMENTS, main

#: defects of issue 16 open on this branch; a failing criterion tagged with one is expected
KNOWN_OPEN: set[str] = set()   # none open: see the README's Reliability
#: criteria whose figure depends on the machine's load (absolute RTF); reported, not asserted
LOAD = {"load"}


def test_quick_suite_runs_every_experiment_and_passes_what_is_not_a_known_defect(tmp_path):
    r = subprocess.run([sys.executable, "-m", "ballscrew_ros.stress", "--all", "--quick",
                        "--keep", str(tmp_path)], check=False, env=local_ros_env(),
                       capture_output=True, text=True, timeout=1200)
    assert r.returncode in (0, 1), r.stderr[-3000:]
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["quick"] is True
    results = summary["stress"]
    assert list(results) == list(EXPERIMENTS)
    for name, res in results.items():
        assert not res["error"], f"{name} broke: {res['error']}"
        assert res["criteria"] or res["skipped"], f"{name} judged nothing"
        assert f"{name}: {'PASS' if res['passed'] else 'FAIL'}" in r.stdout
    unexpected = [f"{name}: {c['name']}: {c['detail']}" for name, res in results.items()
                  for c in res["criteria"]
                  if not c["passed"] and not set(c["defects"]) & (KNOWN_OPEN | LOAD)]
    assert not unexpected, "\n".join(unexpected)
    assert summary["passed"] == all(res["passed"] for res in results.values())


def test_bad_arguments_exit_2(capsys):
    assert main(["no-such-experiment"]) == 2
    assert main([]) == 2
    assert main(["--all", "--soak-minutes", "0"]) == 2
    assert "unknown experiment" in capsys.readouterr().err
