# SPDX-License-Identifier: Apache-2.0
"""G-code part programs: the parser (each rejected word names its line), modal units and
distance modes, dwells and LOAD comments, planned durations, the offline run and its CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from timeseries_support import DRIVE_OUTPUTS, KINEMATIC_COLUMNS, NO_FRICTION

from ballscrew_ros.motion.gcode import DWELL, FEED, RAPID, ProgramError, parse
from ballscrew_ros.motion.program import (
    LOAD_LEAD,
    PLAN_MARGIN,
    Series,
    plan,
    run_offline,
    tabulate,
)
from ballscrew_ros.node_settings import default_cascade
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import default_params, load_params
from ballscrew_ros.session import default_limits

FAST = load_params(overrides={"integrator.dt": 1e-4})
PROGRAMS = Path(__file__).resolve().parents[2] / "config" / "programs"


@pytest.mark.parametrize(
    "text,line,word",
    [
        ("G21\nG1 Z1 F100\nG2 Z2", 3, "G2"),
        ("G0 Z1\n\nM3", 3, "M3"),
        ("(ok)\nG1 Z1 F100 S200", 2, "S200"),
        ("G0 Z1 T1", 1, "T1"),
        ("G1 Z1", 1, "F"),
        ("G4", 1, "P"),
        ("G0 Z1 (LOAD Q=3)", 1, "Q=3"),
        ("G0 Z1 ?", 1, "?"),
        ("G21\nG1 Z1 F0", 2, "F = 0 is out of range (0,"),
        ("G4 P-1", 1, "P = -1 s is out of range"),
        ("(LOAD FREQ=-5)\nG0 Z1", 1, "FREQ = -5 Hz is out of range [0,"),
        ("G0 Z1 (LOAD Z=abc)", 1, "Z: expected a number, got 'abc'"),
        ("G0 Z1 (LOAD AZ=inf)", 1, "AZ: inf is not finite"),
    ],
)
def test_rejected_words_name_their_line(text, line, word):
    with pytest.raises(ProgramError, match=rf"line {line}:.*{__import__('re').escape(word)}"):
        parse(text)


def test_modes_units_dwell_and_loads():
    p = parse(
        "%\nN10 G21 G90 (LOAD Z=5000)\nN20 G0 Z10 X3 ; X ignored\nN30 G91 G1 Z-2 F600\n"
        "N40 G4 P0.5 (LOAD AZ=60 FREQ=200)\nN50 G20 G90 G1 Z1 F10\nN60 X4 Y2\nM30\n%\n"
    )
    kinds = [b.kind for b in p.blocks]
    assert kinds == [RAPID, FEED, DWELL, FEED]
    assert [round(b.target, 9) for b in p.blocks] == [0.010, 0.008, 0.008, 0.0254]
    assert p.blocks[1].feed == pytest.approx(0.6 / 60) and p.blocks[3].feed == pytest.approx(
        10 * 0.0254 / 60
    )
    assert p.blocks[2].dwell == 0.5
    assert p.blocks[0].load == Load.axial(force=5000.0)
    assert p.blocks[2].load == Load.axial(5000.0, 60.0, 2 * math.pi * 200.0) == p.blocks[3].load
    assert len(p.warnings) == 1 and "X3" in p.warnings[0]  # one warning for the program
    with pytest.raises(ProgramError, match="line 2: .*after the program's end"):
        parse("M2\nG0 Z1")
    assert parse("G0 W5", axis_letter="W").blocks[0].target == pytest.approx(0.005)


def test_duration_covers_distance_over_feed_and_the_acceleration_phases():
    limits = default_limits(FAST)  # the node's defaults (config/feed_axis.yaml)
    a, j = PLAN_MARGIN * limits.profile.acceleration, PLAN_MARGIN * limits.profile.jerk
    for feed_mm_min in (200, 800, 5000):
        (pb,) = plan(parse(f"G1 Z20 F{feed_mm_min}"), 0.5, limits)
        v = feed_mm_min * 1e-3 / 60
        # at least distance/feed plus the time lost ramping up and down: v/a (+ a/j with jerk)
        assert pb.duration >= 0.020 / v + v / a - 1e-9
        assert pb.duration >= 0.020 / v + min(v / a + a / j, 2 * (v / j) ** 0.5) - 1e-9
        assert pb.points[-1].position == pytest.approx(0.52) and pb.points[-1].time == pb.duration


def test_target_beyond_the_travel_is_refused():
    with pytest.raises(ProgramError, match="line 1: travel 600.000 mm .*soft travel limits"):
        plan(parse("G0 Z600"), 0.5, default_limits(FAST))


def test_offline_run_reaches_the_program_end():
    r = run_offline(
        parse("G21 G90\nG1 Z2 F600 (LOAD Z=2000)\nG4 P0.1\nG0 Z0 (LOAD Z=0)\nM30"), FAST
    )
    s = r.run.summary
    assert s["blocks"] == 3 and abs(s["final_position_m"]) < 1e-6  # back at zero, unloaded
    assert s["duration_s"] >= sum(pb.duration for pb in r.planned) + 2 * LOAD_LEAD - 1e-3
    # in whole ns as written, not the integrator's sum of steps (0.8159999999999265 here,
    # 5.5090000000004995 for the demo program)
    assert repr(s["duration_s"]) == repr(round(s["duration_s"], 9)), s["duration_s"]
    assert [pb.lead for pb in r.planned] == [LOAD_LEAD, 0.0, LOAD_LEAD]
    assert s["max_velocity_m_s"] <= default_limits(FAST).profile.velocity * 1.01
    assert all(np.isfinite([row["vibration_rms_m"] for row in r.run.rows]))
    assert r.run.rows[0]["loaded_balls"] < r.run.rows[2]["loaded_balls"]  # 2 kN unloads some


def test_time_at_the_torque_limit_per_block():
    """Issue 20: in servo mode each block has torque_saturated_s, the time it spent at
    drive.torque_limit: with a 2 N·m limit a rapid and a F3000 feed both saturate while they
    accelerate (the output rows at the limit × the output period, counted from the samples
    here); at the default 30 N·m they never do; a kinematic run has no such column."""
    program = parse("G21 G90\nG0 Z5\nG1 Z0 F3000\nM30")
    cascade = default_cascade({"servo.cycle": 5e-4})
    weak = load_params(
        overrides={"integrator.dt": 1e-4, "drive.model": "servo", "drive.torque_limit": 2.0}
    )
    r = run_offline(program, weak, cascade=cascade)
    s = r.samples
    assert len(s) > 100 and np.diff(s.t) == pytest.approx(1e-3, rel=1e-9)
    for row, pb, start in zip(r.run.rows, r.planned, r.starts):
        window = (s.t > start + pb.lead + 1e-12) & (s.t <= start + pb.total + 1e-9)
        assert row["torque_saturated_s"] == pytest.approx(
            1e-3 * s.torque_saturated[window].sum(), rel=1e-9
        )
        assert 0.005 < row["torque_saturated_s"] < pb.duration
        assert row["peak_torque_nm"] == pytest.approx(2.0, rel=1e-9)
    strong = load_params(overrides={"integrator.dt": 1e-4, "drive.model": "servo"})
    assert [
        row["torque_saturated_s"] for row in run_offline(program, strong, cascade=cascade).run.rows
    ] == [0.0, 0.0]
    assert "torque_saturated_s" not in run_offline(program, FAST).run.rows[0]


@pytest.mark.slow
def test_demo_program_feeds_under_load_are_backdriven():
    """Issue 20 item 5, the demo's program offline (its load and trajectory are one command,
    so no race between two topics moves the load step into a block): the feeds under 5000 N
    take |T| = F p (1 − (1/η − 1)) − T_p − T_c (the drive's friction, docs/model.md), to 3 %
    RMS; the dwells without load need next to nothing."""
    from ballscrew_ros.cli.demo import PROGRAM
    from ballscrew_ros.model.build import build_model

    params = load_params(overrides={"integrator.dt": 1e-4, "drive.model": "servo"})
    rows = run_offline(
        parse(PROGRAM.read_text()), params, cascade=default_cascade({"servo.cycle": 5e-4})
    ).run.rows
    drive = build_model(params).drive
    backdriven = (
        5000.0 * drive.lead_per_rad * (1.0 - drive.efficiency_loss)
        - drive.preload_drag
        - drive.coulomb
    )
    feeds = [row for row in rows if row["line"] in (7, 8, 9, 10)]  # N30-N60
    assert len(feeds) == 4
    for row in feeds:
        assert row["rms_torque_nm"] == pytest.approx(backdriven, rel=0.03), row
        assert row["rms_torque_nm"] <= row["peak_torque_nm"] < drive.torque_limit
    dwells = [row for row in rows if row["line"] in (13, 14, 15, 16)]  # N90-N120
    assert dwells and all(row["peak_torque_nm"] < 0.5 for row in dwells)


def test_time_at_the_torque_limit_counts_each_rows_span():
    """A saturated joint row stands for the time since the row before it (live recordings'
    rows need not be evenly spaced); the first row for the usual spacing."""
    t = np.array([0.01, 0.02, 0.03, 0.05, 0.06, 0.10])
    sat = np.array([1.0, 0.0, 1.0, 1.0, 0.0, 1.0])
    zeros = np.zeros(t.size)
    series = Series(
        t=t,
        deflection_z=zeros,
        acceleration_z=zeros,
        t_joint=t,
        position=zeros,
        velocity=zeros,
        following_error=zeros,
        loaded_balls=zeros,
        motor_torque=zeros,
        torque_saturated=sat,
    )
    block = plan(parse("G1 Z1 F100"), 0.5, default_limits(FAST))[0]
    first, rest = (replace(block, duration=d) for d in (0.025, 0.08))
    run = tabulate([first, rest], [0.0, 0.025], series, 0.5, 0.105)
    # rows ≤ 0.025: 0.01 (first, 0.01 s) and 0.02 (not); then 0.03 (0.01 s), 0.05 (0.02 s),
    # 0.10 (0.04 s)
    assert run.rows[0]["torque_saturated_s"] == pytest.approx(0.01, abs=1e-12)
    assert run.rows[1]["torque_saturated_s"] == pytest.approx(0.07, abs=1e-12)


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.cli.program", *args, "--set", "integrator.dt=1e-4"],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


@pytest.mark.slow
def test_cli_run_writes_the_table_and_outputs(tmp_path):
    out = tmp_path / "out"
    r = run_cli("run", str(PROGRAMS / "reversal.nc"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert {
        "blocks",
        "duration_s",
        "final_position_m",
        "max_following_error_m",
        "max_velocity_m_s",
        "max_acceleration_m_s2",
    } <= summary.keys()
    assert "peak FE µm" in r.stdout
    for name in ("timeseries.npz", "blocks.csv", "summary.json", "position.png", "vibration.png"):
        assert (out / name).stat().st_size > 0
    q = run_cli("run", str(PROGRAMS / "reversal.nc"), "--quiet")
    assert q.returncode == 0 and len(q.stdout.strip().splitlines()) == 1


@pytest.mark.slow
@pytest.mark.parametrize(
    "text,message",
    [("G1 Z1 F100\nG5 Z2", "line 2: unsupported word 'G5'"), ("G0 Z900", "soft travel limits")],
)
def test_cli_bad_program_exits_2_with_the_reason(tmp_path, text, message):
    prog = tmp_path / "bad.nc"
    prog.write_text(text)
    r = run_cli("run", str(prog))
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr
    missing = run_cli("run", str(tmp_path / "none.nc"))
    assert missing.returncode == 2 and "cannot read the part program" in missing.stderr


@pytest.mark.slow
def test_cli_servo_outputs_carry_the_drive(tmp_path):
    """Issue 20: ballscrew-program run in servo mode writes the drive's columns (the same set as
    ballscrew-sim, with the set-point and following error). Every friction term 0, a 10 mm move
    at 1200 mm/min under F_z = 2 kN: at the constant feed the motor torque is the load's
    −F_z P_h/2π within 2 %, the current T/K_t. A kinematic run writes exactly the old columns."""
    prog = tmp_path / "feed.nc"
    prog.write_text("G21 G90 (LOAD Z=2000)\nG1 Z10 F1200\nM30\n")
    servo = tmp_path / "servo"
    r = run_cli(
        "run",
        str(prog),
        "--quiet",
        "--out",
        str(servo),
        "--set",
        "drive.model=servo",
        "--set",
        "servo.cycle=5e-4",
        *NO_FRICTION,
    )
    assert r.returncode == 0, r.stderr
    data = np.load(servo / "timeseries.npz")
    assert list(data.keys())[-2:] == ["setpoint", "following_error"]
    assert set(data.keys()) == {*KINEMATIC_COLUMNS, *DRIVE_OUTPUTS, "setpoint", "following_error"}
    p = default_params().geometry.lead / (2 * np.pi)
    cruise = np.abs(data["feed_velocity"] - 0.02) < 1e-3 * 0.02  # at F1200, 0.02 m/s
    assert cruise.sum() > 100
    np.testing.assert_allclose(data["motor_torque"][cruise], -2000.0 * p, rtol=0.02)
    np.testing.assert_allclose(
        data["motor_current"],
        data["motor_torque"] / default_params().drive.torque_constant,
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        p * (data["theta_n"] - data["theta_n"][0]),
        data["nut_position"] - data["nut_position"][0],
        atol=1e-12,
    )
    blocks = (servo / "blocks.csv").read_text().splitlines()
    assert blocks[0].split(",")[-1] == "torque_saturated_s"
    assert float(blocks[1].split(",")[-1]) == 0.0  # 5 N·m of 30: never at it
    kinematic = tmp_path / "kinematic"
    r = run_cli("run", str(prog), "--quiet", "--out", str(kinematic))
    assert r.returncode == 0, r.stderr
    assert "torque_saturated_s" not in (kinematic / "blocks.csv").read_text()
    assert list(np.load(kinematic / "timeseries.npz").keys()) == [
        *KINEMATIC_COLUMNS,
        "setpoint",
        "following_error",
    ]


def test_shipped_programs_parse():
    names = sorted(p.name for p in PROGRAMS.glob("*.nc"))
    assert "demo.nc" in names and len(names) >= 3
    for path in PROGRAMS.glob("*.nc"):
        assert parse(path.read_text()).blocks


@pytest.mark.slow
def test_motion_bench_reports_every_figure():
    """The benchmark runs and reports each feed's figures (values printed, not asserted)."""
    # the kinematic axis: the benchmark times its ruckig profile (the servo drive, the node's
    # default, takes a program's set-points as they are)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "ballscrew_ros.bench.motion",
            "--travel-mm",
            "0.5",
            "--set",
            "integrator.dt=1e-4",
            "--set",
            "drive.model=kinematic",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    feeds = json.loads(r.stdout.strip().splitlines()[-1])["feeds"]
    assert set(feeds) == {"200", "400", "600", "800"}
    for f in feeds.values():
        assert f["peak_following_error_um"] > 0 and f["ruckig_us_per_period"] > 0
        assert 0 < f["ruckig_share_of_period_compute"] < 1
