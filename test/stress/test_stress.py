# SPDX-License-Identifier: Apache-2.0
"""The stress suite's quick variant (`python -m ballscrew_ros.stress --all --quick`) run end to
end (domain offsets 90–97): every experiment ran and reported, the last line is the JSON summary,
and every criterion passes except those tied to a defect of issue 16 that is still open on this
branch (KNOWN_OPEN). Timing criteria (rates, latencies, wall time: `timing` in the JSON) are the
stress report's figures: a loaded machine fails them with nothing wrong, so this test only
checks that they were judged and reported, not that they passed."""

from __future__ import annotations

import json
import subprocess
import sys

from domains import domain

from ballscrew_ros.ros.environment import MAX_LOCAL_DOMAIN, local_ros_env
from ballscrew_ros.stress.__main__ import EXPERIMENTS, main
from ballscrew_ros.stress.runner import experiment_domain

#: defects of issue 16 open on this branch; a failing criterion tagged with one is expected
#: (D21, the servo drive back-driven off the screw by a load beyond its holding force under the
#: fuzz, is fixed: such a load is refused, test/axis/test_runaway.py)
KNOWN_OPEN: set[str] = set()
#: the timing criteria the quick suite judges (and reports) on any machine
TIMING = {
    ("fuzz", "imu rate kept"),
    ("flood", "output rate kept"),
    ("flood", "tick p99 bounded"),
    ("soak", "real time kept"),
    ("crash", "at most about one flush period lost"),
}


def test_quick_suite_runs_every_experiment_and_passes_what_is_not_a_known_defect(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "ballscrew_ros.stress",
            "--all",
            "--quick",
            "--keep",
            str(tmp_path),
            "--domain-base",
            str(domain(90)),
        ],
        check=False,
        env=local_ros_env(),
        capture_output=True,
        text=True,
        timeout=1200,
    )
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
    judged = {(name, c["name"]): c for name, res in results.items() for c in res["criteria"]}
    timing = {key for key, c in judged.items() if c["timing"]}
    assert TIMING <= timing, f"timing criteria not judged: {TIMING - timing}"
    for key in timing:  # reported with its figure; pass or fail is the machine's
        assert judged[key]["detail"] and f"{key[1]}" in r.stdout, key
    unexpected = [
        f"{name}: {c['name']}: {c['detail']}"
        for (name, _), c in judged.items()
        if not c["passed"] and not c["timing"] and not set(c["defects"]) & KNOWN_OPEN
    ]
    assert not unexpected, "\n".join(unexpected)
    assert summary["passed"] == all(res["passed"] for res in results.values())


def test_experiment_domains_follow_the_base_and_stay_in_the_local_range():
    assert [experiment_domain(90, i) for i in range(len(EXPERIMENTS))] == list(range(90, 98))
    assert [experiment_domain(98, i) for i in range(5)] == [98, 99, 100, 101, 0]


def test_bad_arguments_exit_2(capsys):
    assert main(["no-such-experiment"]) == 2
    assert main([]) == 2
    assert main(["--all", "--soak-minutes", "0"]) == 2
    assert main(["--all", "--domain-base", str(MAX_LOCAL_DOMAIN + 1)]) == 2
    assert "unknown experiment" in capsys.readouterr().err
