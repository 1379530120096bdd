# SPDX-License-Identifier: Apache-2.0
"""The console scripts around the node: ballscrew-demo --quick end to end, in kinematic and in
servo mode, and clear errors from ballscrew-axis and ballscrew-demo on bad input (domain offsets
75–77, 51)."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest
from domains import domain
from node_harness import ros_env

from ballscrew_ros.bag.reader import bag_info
from ballscrew_ros.cli.demo import PROGRAM
from ballscrew_ros.model.build import build_model
from ballscrew_ros.motion.gcode import parse
from ballscrew_ros.params import load_params


def _run(
    module: str, *args: str, domain_id: int, timeout: float = 600
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        capture_output=True,
        text=True,
        env=ros_env(domain_id),
        timeout=timeout,
    )


def _table(stdout: str) -> list[dict[str, str]]:
    """The demo's per-block table: one dict per block, by column heading."""
    lines = [line for line in stdout.splitlines() if line.strip()]
    head = next(k for k, line in enumerate(lines) if line.split()[:2] == ["block", "line"])
    names = [h.strip() for h in lines[head].split("  ") if h.strip()]
    rows = []
    for line in lines[head + 1 :]:
        cells = line.split()
        if not cells[0].isdigit():
            break
        rows.append(dict(zip(names, cells)))
    return rows


def test_demo_quick_runs_and_records(tmp_path):
    """... and its bag is in ROS time (issue 22 item 9: not at 1970 on model time)."""
    out = tmp_path / "demo"
    launched = time.time_ns()
    r = _run("ballscrew_ros.cli.demo", "--quick", "--out", str(out), domain_id=domain(75))
    assert r.returncode == 0, r.stdout + r.stderr + (out / "axis.log").read_text()
    meta = bag_info(out / "bag").metadata
    assert launched < int(meta.custom_data["stamp_origin_ns"]) <= meta.start_ns < time.time_ns()
    blocks = len(parse(PROGRAM.read_text()).blocks)
    assert "z RMS µm" in r.stdout and f'"blocks": {blocks}' in r.stdout
    # the node runs the servo drive by default: every block has its motor torque
    assert "-" not in {row["T peak N·m"] for row in _table(r.stdout)}
    info = bag_info(out / "bag")
    topics = {t.name: t.message_count for t in info.metadata.topics}
    assert topics["/worktable/imu"] > 300 and topics["/joint_trajectory"] == blocks
    assert str(out / "bag") in r.stdout and "Foxglove" in r.stdout
    again = _run("ballscrew_ros.cli.demo", "--quick", "--out", str(out), domain_id=domain(75))
    assert again.returncode != 0 and "refusing to overwrite" in again.stderr


@pytest.mark.slow
def test_demo_in_servo_mode_shows_following_error_and_torque_per_block(tmp_path):
    """Issue 20 item 5: with the node in drive.model = servo the demo's table gives each block's
    peak following error and peak/RMS motor torque (read from servo/state). Under the program's
    5000 N the feeds are backdriven by the load, between |T| = F p (1 − (1/η − 1)) − T_p − T_c
    moving and F p at rest: the client sends the load and the trajectory on two topics, so on a
    loaded machine the node may take the load a period or more after the move began and the
    load step's transient falls into the block (11.5 quiet, 12.6 N·m seen under load for the
    first feed). The 3 % figure is test_program's, offline, where both are one command."""
    out = tmp_path / "demo"
    r = _run(
        "ballscrew_ros.cli.demo",
        "--quick",
        "--speed-factor",
        "0",
        "--out",
        str(out),
        "--set",
        "model.drive.model:=servo",
        "--set",
        "model.integrator.dt:=1e-4",
        "--set",
        "servo.cycle:=0.0005",
        domain_id=domain(51),
    )
    assert r.returncode == 0, r.stdout + r.stderr + (out / "axis.log").read_text()
    rows = _table(r.stdout)
    assert len(rows) == len(parse(PROGRAM.read_text()).blocks)
    drive = build_model(load_params(overrides={"drive.model": "servo"})).drive
    backdriven = (
        5000.0 * drive.lead_per_rad * (1.0 - drive.efficiency_loss)
        - drive.preload_drag
        - drive.coulomb
    )
    feeds = [row for row in rows if row["line"] in ("7", "8", "9", "10")]  # N30-N60
    assert len(feeds) == 4
    held = 5000.0 * drive.lead_per_rad
    for row in feeds:
        assert 0.97 * backdriven <= float(row["T rms N·m"]) <= 1.05 * held, row
        assert float(row["T rms N·m"]) <= float(row["T peak N·m"]) < drive.torque_limit
        assert float(row["peak FE µm"]) > 10.0  # the position loop's lag at the feed
    dwells = [row for row in rows if row["line"] in ("13", "14", "15", "16")]  # N90-N120
    assert dwells and all(float(row["T peak N·m"]) < 0.5 for row in dwells)
    topics = {t.name for t in bag_info(out / "bag").metadata.topics}
    assert "/servo/state" in topics


def test_axis_rejects_bad_parameters_at_start(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = _run(
        "ballscrew_ros.cli.axis",
        "--ros-args",
        "-p",
        "pose_rate:=7",
        domain_id=domain(76),
        timeout=120,
    )
    assert r.returncode == 2 and "pose_rate" in r.stderr and "Traceback" not in r.stderr, r.stderr
    r = _run(
        "ballscrew_ros.cli.axis",
        "--ros-args",
        "-p",
        "model.preload.axial_preload:=-5.0",
        domain_id=domain(76),
        timeout=120,
    )
    assert r.returncode == 2 and "preload.axial_preload" in r.stderr, r.stderr
    r = _run(
        "ballscrew_ros.cli.axis",
        "--ros-args",
        "-p",
        "speed_factor:=-1.0",
        domain_id=domain(76),
        timeout=120,
    )
    assert r.returncode == 2 and "speed_factor" in r.stderr, r.stderr
    r = _run(
        "ballscrew_ros.cli.axis",
        "--ros-args",
        "-p",
        "model_params_file:=no_such.yaml",
        domain_id=domain(76),
        timeout=120,
    )
    assert r.returncode == 2 and "no_such.yaml" in r.stderr and "Traceback" not in r.stderr


def test_node_bench_quick_reports():
    """The benchmark runs and reports every figure, the kinematic axis' in the same run too
    (values are printed, not asserted)."""
    import json

    r = _run(
        "ballscrew_ros.bench.node",
        "--quick",
        "--kinematic-baseline",
        "--set",
        "model.integrator.dt:=0.0001",
        "--set",
        "servo.cycle:=0.0005",
        domain_id=domain(77),
    )
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout.strip().splitlines()[-1])
    assert result["rates_hz"]["worktable/imu"] > 0 and result["rtf"]
    assert set(result["node_tick_ms"]) == {"p50", "p99", "max"}
    assert result["cpu_percent"]["node"] > 0 and result["cores_at_rtf_1"] > 0
    assert result["kinematic_baseline"]["cpu_percent"]["node"] > 0
    assert result["cpu_over_kinematic"] > 0 and "× the kinematic axis" in r.stdout
