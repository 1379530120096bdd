# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-sim` as a user runs it: a real process, real files, clear errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from timeseries_support import DRIVE_OUTPUTS, KINEMATIC_COLUMNS, NO_FRICTION


def sim(*args, check=True):
    proc = subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.sim", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


@pytest.mark.slow
def test_run_writes_outputs_and_summary(tmp_path):
    out = tmp_path / "run"
    proc = sim(
        "run",
        "--rpm",
        "600",
        "--force-z",
        "5000",
        "--duration",
        "0.03",
        "--dt",
        "1e-5",
        "--out",
        str(out),
        "--quiet",
    )
    summary = json.loads(proc.stdout)
    for key in (
        "mean_z_um",
        "p2p_z_um",
        "ball_passage_hz",
        "ball_passage_hz_measured",
        "loaded_balls_min",
        "loaded_balls_max",
        "steps",
        "wall_s",
        "rtf",
    ):
        assert key in summary
    assert summary["steps"] == 3000
    assert 13.0 < summary["mean_z_um"] < 16.0  # static 14.55 µm under 5 kN at ξ = 0.5
    assert summary["ball_passage_hz"] == pytest.approx(81.5, rel=1e-3)
    for name in ("timeseries.csv", "timeseries.npz", "z.png", "summary.json"):
        assert (out / name).stat().st_size > 0
    data = np.load(out / "timeseries.npz")
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "z_w" in header and "a_z_w" in header
    assert data["t"].size == 300 and data["z_w"].mean() * 1e6 == pytest.approx(
        summary["mean_z_um"], rel=0.05
    )
    assert (out / "z.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_ball_passage_from_simulated_spectrum_200_mm_min():
    """1.6967 Hz at 200 mm/min (MODEL.md §8), ±0.5 %, from the spectrum of the simulated z_w."""
    proc = sim(
        "run",
        "--feed-mm-min",
        "200",
        "--force-z",
        "5000",
        "--duration",
        "3.6",
        "--dt",
        "5e-5",
        "--output-period",
        "5e-4",
        "--fixed-position",
        "--quiet",
    )
    summary = json.loads(proc.stdout)
    assert summary["ball_passage_hz"] == pytest.approx(1.6967, rel=0.005)
    assert summary["ball_passage_hz_measured"] == pytest.approx(1.6967, rel=0.005)


@pytest.mark.slow
def test_scenario_file_and_set(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(
        "feed_mm_min: 400\nforce: [0, 0, 2000]\nduration: 0.01\ndt: 1.0e-5\n"
        "params:\n  preload:\n    axial_preload: 2500\n"
    )
    a = json.loads(sim("run", "--scenario", str(scenario), "--quiet").stdout)
    b = json.loads(
        sim(
            "run", "--scenario", str(scenario), "--set", "geometry.contact_angle_deg=50", "--quiet"
        ).stdout
    )
    assert b["mean_z_um"] < a["mean_z_um"]  # larger α0: stiffer


@pytest.mark.slow
def test_static_json():
    out = json.loads(sim("static", "--position", "0.5", "--force-z", "5000").stdout)
    assert out["z_um"] == pytest.approx(14.55, rel=0.01)
    assert out["loaded_balls"]["right"] > out["loaded_balls"]["left"]


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, words",
    [
        (["run", "--set", "preload.axial_preload=-1"], ["preload.axial_preload", "out of range"]),
        (["run", "--set", "bogus"], ["dotted.key=value"]),
        (["static", "--position", "1.5"], ["position", "(0, 1)"]),
        (["run", "--scenario", "/nonexistent/s.yaml"], ["cannot read"]),
        (["run", "--duration", "-1"], ["duration"]),
        (["run", "--excite-freq", "nan", "--excite-z", "10"], ["not finite"]),
        # sizes are checked before anything is allocated (was: MemoryError, numba TypingError)
        (["run", "--duration", "1e9"], ["1e+13 samples", "GiB", "shorten the duration"]),
        (["run", "--dt", "1e-300"], ["Newmark steps", "raise dt"]),
        # a command the axis refuses is a CommandError (a BallscrewError), not a bare ValueError
        (
            ["run", "--set", "drive.model=servo", "--force-z", "20000"],
            ["axial load 20000 N exceeds what the drive holds", "11781 N"],
        ),
    ],
)
def test_bad_input_is_a_clear_error(args, words):
    proc = sim(*args, check=False)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    for w in words:
        assert w in proc.stderr


@pytest.mark.slow
def test_bad_scenario_key(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("feed_mm_min: 200\nspeed: 3\n")
    proc = sim("run", "--scenario", str(f), check=False)
    assert proc.returncode == 2 and "speed" in proc.stderr and "unknown scenario key" in proc.stderr


@pytest.mark.parametrize("text", ["", "# nothing\n", "{}\n"])
def test_an_empty_scenario_file_is_refused(tmp_path, text):
    """Before the fix an empty scenario ran the flags' scenario (exit 0)."""
    from ballscrew_ros.params import ParameterError, read_yaml
    from ballscrew_ros.simulate import scenario_from_mapping

    f = tmp_path / "empty.yaml"
    f.write_text(text)
    with pytest.raises(ParameterError, match="no scenario given \\(the file is empty\\)"):
        scenario_from_mapping(read_yaml(f), str(f))
    if not text:
        proc = sim("run", "--scenario", str(f), "--duration", "0.001", "--quiet", check=False)
        assert proc.returncode == 2 and f"{f}: no scenario given" in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr


def test_run_size_is_checked_before_allocating():
    from ballscrew_ros.params import ParameterError, load_params
    from ballscrew_ros.simulate import MAX_SAMPLE_BYTES, Scenario

    params = load_params()
    Scenario(params=params, duration=1.0).check()  # 10^4 samples, 10^6 steps: fine
    with pytest.raises(ParameterError, match="samples"):
        Scenario(params=params, duration=1e9).check()
    # just over the memory bound by the output period alone
    with pytest.raises(ParameterError, match="GiB"):
        Scenario(params=params, duration=float(MAX_SAMPLE_BYTES), output_period=1e-3).check()
    tiny = load_params(overrides={"integrator.dt": 1e-300})
    with pytest.raises(ParameterError, match="Newmark steps"):
        Scenario(params=tiny, duration=0.05).check()


@pytest.mark.slow
def test_library_writes_the_folder_and_never_overwrites(tmp_path):
    """sim_outputs.simulate_to_folder (what `run --out` calls): the four files, the summary as
    in summary.json plus `out`; a folder that holds anything is refused before the run."""
    from ballscrew_ros.operating_point import Load
    from ballscrew_ros.params import ParameterError, load_params
    from ballscrew_ros.sim_outputs import simulate_to_folder
    from ballscrew_ros.simulate import Scenario

    scenario = Scenario(
        params=load_params(overrides={"integrator.dt": 1e-5}),
        load=Load.axial(force=5000.0),
        duration=0.005,
    )
    out = tmp_path / "run"
    run = simulate_to_folder(scenario, out, backend="reference")
    assert sorted(p.name for p in out.iterdir()) == [
        "summary.json",
        "timeseries.csv",
        "timeseries.npz",
        "z.png",
    ]
    assert run.summary.pop("out") == str(out)
    assert json.loads((out / "summary.json").read_text()) == run.summary
    assert run.result.steps == 500
    with pytest.raises(ParameterError, match="not empty"):
        simulate_to_folder(scenario, out)


@pytest.mark.slow  # two simulator processes (~4 s)
def test_excite_freq_is_in_hz(tmp_path):
    """Issue 22 item 10: --excite-freq 200 is f = 200 Hz (as excitation.frequency and FREQ=),
    so the worktable's z response peaks at 200 Hz, not at 200 rad/s = 31.8 Hz."""
    out = tmp_path / "run"
    sim(
        "run",
        "--excite-z",
        "1000",
        "--excite-freq",
        "200",
        "--duration",
        "0.1",
        "--dt",
        "1e-5",
        "--output-period",
        "2e-4",
        "--fixed-position",
        "--out",
        str(out),
        "--quiet",
    )
    data = np.load(out / "timeseries.npz")
    z = data["z_w"][data["t"] > 0.02]
    z = z - z.mean()
    freqs = np.fft.rfftfreq(z.size, 2e-4)
    peak = freqs[np.argmax(np.abs(np.fft.rfft(z * np.hanning(z.size))))]
    assert abs(peak - 200.0) < 15.0, peak


@pytest.mark.slow
def test_servo_settings_with_set(tmp_path):
    """Issue 20: --set servo.* reaches the drive, as in ballscrew-program run. A proportional-only
    velocity loop (servo.velocity_integral_time=0) holds a constant feed under a 1 kN load with
    the velocity error e = T/K_p its torque needs (K_p = servo.velocity_gain); the default PI
    loop takes that error out. The output rows are whole drive cycles (servo.cycle); the drive's
    columns are in the time series. Without drive.model=servo a servo.* setting is refused."""
    refused = sim("static", "--set", "servo.kv=10", check=False)
    assert refused.returncode == 2, refused.stderr
    assert "servo.kv" in refused.stderr and "drive.model=servo" in refused.stderr
    steady = {}
    for ti in ("0", "0.008"):
        out = tmp_path / f"ti_{ti}"
        sim(
            "run",
            "--feed-mm-min",
            "1000",
            "--force-z",
            "1000",
            "--duration",
            "0.4",
            "--dt",
            "1e-4",
            "--set",
            "drive.model=servo",
            "--set",
            "servo.cycle=5e-4",
            "--set",
            "servo.velocity_gain=2.5",
            "--set",
            f"servo.velocity_integral_time={ti}",
            "--out",
            str(out),
            "--quiet",
        )
        data = np.load(out / "timeseries.npz")
        np.testing.assert_allclose(np.diff(data["t"]), 5e-4, rtol=1e-9)
        tail = data["t"] > 0.3
        steady[ti] = (data["velocity_error"][tail].mean(), data["motor_torque"][tail].mean())
    error, torque = steady["0"]
    assert abs(torque) > 1.0  # N·m: the load's torque
    assert error == pytest.approx(torque / 2.5, rel=1e-3)
    assert abs(steady["0.008"][0]) < 1e-3 * abs(error)


@pytest.mark.slow
def test_servo_time_series_carries_the_drive(tmp_path):
    """Issue 20: in servo mode timeseries.npz and .csv carry the drive's outputs and DOFs. With
    every friction term 0, at a constant 1200 mm/min under F_z = 2 kN, the motor torque is the
    load's T = −F_z P_h/2π (the load pushes along the feed: the motor brakes) within 2 %, the
    current T/K_t; p θ_n is the nut's travel, p θ̇_n and p θ̈_n its feed velocity and
    acceleration. A kinematic run's files have exactly the old columns."""
    from ballscrew_ros.params import default_params

    out = tmp_path / "servo"
    sim(
        "run",
        "--feed-mm-min",
        "1200",
        "--force-z",
        "2000",
        "--duration",
        "0.2",
        "--dt",
        "1e-4",
        "--set",
        "drive.model=servo",
        "--set",
        "servo.cycle=5e-4",
        *NO_FRICTION,
        "--out",
        str(out),
        "--quiet",
    )
    data = np.load(out / "timeseries.npz")
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header == list(data.keys())
    for prefix in ("", "v_", "a_"):  # beside the contact DOFs
        assert header.index(f"{prefix}theta_m") == header.index(f"{prefix}theta_y") + 1
    assert set(header) == set(KINEMATIC_COLUMNS) | set(DRIVE_OUTPUTS)
    g, drive = default_params().geometry, default_params().drive
    p = g.lead / (2 * np.pi)
    tail = data["t"] > 0.1
    expected = -2000.0 * p
    assert abs(expected) > 5.0  # N·m: a torque to measure
    np.testing.assert_allclose(data["motor_torque"][tail], expected, rtol=0.02)
    np.testing.assert_allclose(
        data["motor_current"], data["motor_torque"] / drive.torque_constant, rtol=1e-12
    )
    assert not data["torque_saturated"].any()
    travel = data["nut_position"] - data["nut_position"][0]
    np.testing.assert_allclose(p * (data["theta_n"] - data["theta_n"][0]), travel, atol=1e-12)
    np.testing.assert_allclose(p * data["v_theta_n"], data["feed_velocity"], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(
        p * data["a_theta_n"], data["feed_acceleration"], rtol=1e-12, atol=1e-12
    )
    np.testing.assert_array_equal(data["theta_m"], data["motor_angle"])
    np.testing.assert_array_equal(data["v_theta_m"], data["motor_velocity"])
    twist = data["theta_m"][tail] - data["theta_n"][tail]  # the screw's torsion under T
    assert np.all(twist * expected > 0)
    kinematic = tmp_path / "kinematic"
    sim(
        "run",
        "--feed-mm-min",
        "1200",
        "--force-z",
        "2000",
        "--duration",
        "0.01",
        "--dt",
        "1e-4",
        "--out",
        str(kinematic),
        "--quiet",
    )
    assert list(np.load(kinematic / "timeseries.npz").keys()) == KINEMATIC_COLUMNS
    assert (kinematic / "timeseries.csv").read_text().splitlines()[0].split(
        ","
    ) == KINEMATIC_COLUMNS
