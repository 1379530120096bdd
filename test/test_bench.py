# SPDX-License-Identifier: Apache-2.0
"""``ballscrew-bench [BENCHMARK]``: the first word picks a module of ballscrew_ros/bench/ (none:
the model benchmark), the rest are its options. Only --help here: the benchmarks themselves run
in test_fast.py (model), test_program.py (motion), test_node_cli.py (node) and test_dataset.py
(dataset)."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from ballscrew_ros.bench.__main__ import BENCHMARKS, main

BENCH = Path(__file__).resolve().parents[1] / "ballscrew_ros" / "bench"


def test_every_benchmark_module_is_listed():
    modules = {p.stem for p in BENCH.glob("*.py") if not p.stem.startswith("__")}
    assert modules == set(BENCHMARKS)


@pytest.mark.parametrize("name", sorted(BENCHMARKS))
def test_the_first_word_picks_the_benchmark(name, capsys, monkeypatch):
    """``ballscrew-bench NAME --help`` is that module's help, and it is what ran."""
    ran = []
    module = importlib.import_module(f"ballscrew_ros.bench.{name}")
    real = module.main
    monkeypatch.setattr(module, "main", lambda argv: ran.append(argv) or real(argv))
    with pytest.raises(SystemExit) as done:
        main([name, "--help"])
    assert done.value.code == 0 and ran == [["--help"]]
    usage = capsys.readouterr().out.splitlines()[0]
    assert usage.startswith("usage: ballscrew-bench") and name in usage, usage


def test_no_word_is_the_model_benchmark(capsys, monkeypatch):
    import ballscrew_ros.bench.model as model

    ran = []
    monkeypatch.setattr(model, "main", lambda argv: ran.append(argv) or 0)
    assert main(["--quick"]) == 0 and ran == [["--quick"]]
    assert main([]) == 0 and ran[-1] == []
    main(["--help"])  # the list of benchmarks, then the model's help
    out = capsys.readouterr().out
    assert all(f"\n  {name} " in out for name in BENCHMARKS) and ran[-1] == ["--help"]


def test_an_unknown_benchmark_is_refused(capsys):
    assert main(["nod", "--quick"]) == 2
    assert "no benchmark 'nod'" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, why",
    [
        (["--set", "model.drive.model:=kinematic"], "leave model.drive.model to the config"),
        (["--axes", "1"], "for one node, not with --axes"),
    ],
)
def test_the_kinematic_baseline_is_refused_where_it_compares_nothing(args, why, capsys):
    """Refused before any node starts: the node against itself, or a machine of axes."""
    assert main(["node", "--kinematic-baseline", *args]) == 2
    assert why in capsys.readouterr().err


@pytest.mark.slow
def test_python_m_bench_is_ballscrew_bench():
    res = subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.bench", "study", "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0 and "--points" in res.stdout, res.stderr


@pytest.mark.slow
def test_the_motion_benchmark_times_ruckig_on_the_kinematic_axis(capsys):
    """It runs the node's model with drive.model: kinematic, where ruckig plans the motion (in
    servo mode it plans nothing: it once divided by that zero count)."""
    from ballscrew_ros.bench import motion

    assert motion.main(["--travel-mm", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["drive_model"] == "kinematic"
    for feed in out["feeds"].values():
        assert feed["ruckig_us_per_period"] > 0 and 0 < feed["ruckig_share_of_period_compute"] < 1
    assert set(out["trajectory_sample_us"]) == {"100", "10000"}
    assert all(us > 0 for us in out["trajectory_sample_us"].values())
    assert out["trajectory_sample_long_over_short"] > 0
    take = out["trajectory_take_ms"]
    assert take["from_bytes"] > 0 and take["through_rclpy_objects"] > 0
    assert out["trajectory_take_bytes_over_objects"] == pytest.approx(
        take["from_bytes"] / take["through_rclpy_objects"]
    )
    assert motion.main(["--travel-mm", "1", "--set", "drive.model=servo"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert all(feed["ruckig_us_per_period"] is None for feed in out["feeds"].values())
