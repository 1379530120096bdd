# SPDX-License-Identifier: Apache-2.0
"""ballscrew-compare end to end: a real simulated run (the offline simulator) against a
'measured' copy of it (delayed, noisy, in g, another rate, another format), a log alone, the
MFPT record, through the library (analysis/compare_run.py); and as a command: bad input (clear
message, exit 2, no traceback), a real process."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.signal
from html_support import parse_page
from rosbags.typesys import Stores, get_typestore

from ballscrew_ros.analysis import orders, synthetic_run
from ballscrew_ros.analysis.compare_run import CompareInputs, run_compare, summary_lines
from ballscrew_ros.analysis.loaders import G0
from ballscrew_ros.analysis.metrics import CompareResult
from ballscrew_ros.cli.compare import main
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.sim_outputs import simulate_to_folder
from ballscrew_ros.simulate import Scenario
from ballscrew_ros.units import feed_from_mm_min

MFPT = (
    Path(__file__).resolve().parents[2]
    / ".."
    / "shared"
    / "data"
    / "mfpt-inner-race"
    / "InnerRaceFault_vload_1.mat"
)
FEED = 6000.0  # mm/min: ball passage ≈ 50.9 Hz
SIM_RATE = 10_000.0  # Hz (output period 1e-4 s)
LAG = 25  # samples of the simulated rate
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "run"
    scenario = Scenario(
        params=load_params(overrides={"integrator.dt": 1e-5}),
        feed_velocity=feed_from_mm_min(FEED),
        load=Load.axial(force=2000.0),
        duration=0.4,
        output_period=1e-4,
    )
    simulate_to_folder(scenario, out)
    return out


def compare(**inputs) -> CompareResult:
    """The library's comparison (its metrics block in OUT/metrics.json)."""
    return run_compare(CompareInputs(**inputs))


def sensor_reading(sim_run: Path) -> tuple[np.ndarray, np.ndarray]:
    data = np.load(sim_run / "timeseries.npz")
    return data["t"], data["a_z_w"] + data["feed_acceleration"]


def measured_copy(sim_run: Path, noise: float = 0.1, seed: int = 0) -> np.ndarray:
    """The simulated sensor reading delayed by LAG samples, plus white noise (share of RMS)."""
    _, a = sensor_reading(sim_run)
    rng = np.random.default_rng(seed)
    delayed = np.concatenate([np.zeros(LAG), a[:-LAG]])
    return delayed + rng.normal(0, noise * np.std(a), a.size)


def write_csv(path: Path, t: np.ndarray, x: np.ndarray, header: str = "time,acc") -> Path:
    np.savetxt(
        path, np.column_stack([t, x]), delimiter=",", header=header, comments="", fmt="%.12g"
    )
    return path


def run_cli(argv: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.cli.compare", *argv],
        capture_output=True,
        text=True,
        timeout=300,
    )


def check_report(out: Path, roles: set[str]) -> dict:
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["schema"] == "ballscrew_ros.compare/1"
    assert metrics["units"] == "m/s^2"
    assert set(metrics["channels"]) == roles
    for entry in metrics["channels"].values():
        for key in (
            "rms",
            "peak",
            "crest_factor",
            "kurtosis",
            "welch_peaks",
            "envelope_peaks",
            "ball_passage",
            "source_units",
        ):
            assert key in entry
        assert entry["welch_peaks"] and set(entry["welch_peaks"][0]) == {"hz", "amplitude"}
        amps = [p["amplitude"] for p in entry["envelope_peaks"]]
        assert amps == sorted(amps, reverse=True)
    for name in (
        "time_overlay.png",
        "spectra_overlay.png",
        "envelope_spectrum.png",
        "spectrogram.png",
    ):
        data = (out / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 5000
    text = (out / "report.md").read_text()
    assert "m/s²" in text and "envelope_spectrum.png" in text
    page = (out / "report.html").read_text()
    assert page.startswith("<!DOCTYPE html>")
    assert "spectrogram.png" in {img.attrs["src"] for img in parse_page(page).all("img")}
    return metrics


@pytest.mark.slow
def test_model_output_plus_noise(sim_run: Path, tmp_path: Path) -> None:
    """Measured = the model's sensor reading delayed 2.5 ms, noise at 10 % RMS, stored in g:
    lag exact to one sample, correlation > 0.95, NRMSE 0.10 ± 0.04, passage line within 1 % of
    the model's prediction. (The noise fills the valleys between the model's lines, so the
    log-spectral distance is large here; its value is checked on a clean copy below.)"""
    t, _ = sensor_reading(sim_run)
    meas = write_csv(tmp_path / "meas.csv", t, measured_copy(sim_run) / G0)
    out = tmp_path / "report"
    compare(
        measured=str(meas),
        channel="acc",
        units="g",
        sim=str(sim_run),
        feed_mm_min=FEED,
        resolution=5.0,
        band="0:500",
        max_lag=0.05,
        out=str(out),
    )
    m = check_report(out, {"measured", "sim"})
    comp = m["comparison"]
    assert comp["lag_s"] == pytest.approx(LAG / SIM_RATE, abs=1.01 / SIM_RATE)
    assert comp["correlation"] > 0.95
    assert comp["nrmse"] == pytest.approx(0.10, abs=0.04)
    assert comp["spectral_distance_db"] > 0
    assert comp["distance_band_hz"] == [0, 500]
    assert m["prediction"]["ball_passage_hz"] == pytest.approx(50.94, rel=2e-3)
    for role in ("measured", "sim"):
        assert abs(m["channels"][role]["ball_passage"]["error_percent"]) < 1.0
    assert m["channels"]["measured"]["source_units"] == "g"
    assert m["channels"]["measured"]["rms"] == pytest.approx(m["channels"]["sim"]["rms"], rel=0.05)


@pytest.mark.slow
def test_simulated_bag_against_a_faster_measured_log(sim_run: Path, tmp_path: Path) -> None:
    """The run as a bag of /worktable/imu (the project's writer) against a measured log at
    20 kHz: both go to the common 10 kHz rate; lag and correlation as above."""
    t, a = sensor_reading(sim_run)
    bag = _imu_bag(tmp_path / "sim_bag", t, a)
    fast = scipy.signal.resample_poly(measured_copy(sim_run, seed=1), 2, 1)
    meas = write_csv(tmp_path / "fast.csv", t[0] + np.arange(fast.size) / (2 * SIM_RATE), fast)
    out = tmp_path / "report"
    compare(
        measured=str(meas),
        channel="acc",
        sim=str(bag),
        feed_mm_min=FEED,
        resolution=5.0,
        max_lag=0.05,
        out=str(out),
    )
    m = check_report(out, {"measured", "sim"})
    assert m["rate_hz"] == pytest.approx(SIM_RATE)
    assert m["channels"]["measured"]["rate_in_hz"] == pytest.approx(2 * SIM_RATE)
    assert m["comparison"]["lag_s"] == pytest.approx(LAG / SIM_RATE, abs=1.01 / SIM_RATE)
    assert m["comparison"]["correlation"] > 0.95


@pytest.mark.slow
def test_scaled_clean_copy(sim_run: Path, tmp_path: Path) -> None:
    """Twice the model's reading, no delay, no noise: lag 0, correlation 1 (1e-6), NRMSE 0.5
    (the difference is half the measured reference), spectral distance 20 log10 2 = 6.02 dB;
    with no --feed-mm-min the feed comes from the simulated run."""
    t, a = sensor_reading(sim_run)
    meas = write_csv(tmp_path / "meas.csv", t, 2 * a)
    out = tmp_path / "report"
    compare(measured=str(meas), channel="acc", sim=str(sim_run), resolution=5.0, out=str(out))
    m = json.loads((out / "metrics.json").read_text())
    assert m["feed_mm_min"] == pytest.approx(FEED)
    comp = m["comparison"]
    assert comp["lag_samples"] == 0
    assert comp["correlation"] == pytest.approx(1.0, abs=1e-6)
    assert comp["nrmse"] == pytest.approx(0.5, abs=1e-6)
    assert comp["spectral_distance_db"] == pytest.approx(20 * np.log10(2), abs=0.01)


@pytest.mark.slow
def test_log_alone_marks_the_predicted_lines(sim_run: Path, tmp_path: Path) -> None:
    t, _ = sensor_reading(sim_run)
    meas = write_csv(tmp_path / "meas.csv", t, measured_copy(sim_run))
    out = tmp_path / "report"
    compare(measured=str(meas), channel="acc", feed_mm_min=FEED, resolution=5.0, out=str(out))
    m = check_report(out, {"measured"})
    assert m["comparison"] is None
    assert m["prediction"]["harmonics_hz"][1] == pytest.approx(
        2 * m["prediction"]["ball_passage_hz"]
    )
    assert "Predicted ball passage" in (out / "report.md").read_text()


@pytest.mark.slow
def test_known_excitation_gives_the_frf(tmp_path: Path) -> None:
    """White-noise force through a 300 Hz resonance (ζ = 0.05): the FRF peak within 2 % of
    300 Hz and the coherence at the peak above 0.95."""
    rate = 5000.0
    rng = np.random.default_rng(5)
    force = rng.normal(0, 100.0, int(20 * rate))
    b, a = scipy.signal.iirpeak(300.0, 10.0, fs=rate)
    response = scipy.signal.lfilter(b, a, force) / 58.0 + rng.normal(0, 0.01, force.size)
    t = np.arange(force.size) / rate
    out = tmp_path / "report"
    compare(
        measured=str(write_csv(tmp_path / "acc.csv", t, response)),
        channel="acc",
        excitation=str(write_csv(tmp_path / "force.csv", t, force, header="time,force")),
        excitation_channel="force",
        frf_band="100:1000",
        resolution=2.0,
        out=str(out),
    )
    frf = json.loads((out / "metrics.json").read_text())["frf"]
    assert frf["peak_hz"] == pytest.approx(300, rel=0.02)
    assert frf["coherence_at_peak"] > 0.95
    assert frf["units"] == "m/s^2 per N"
    assert "Frequency response" in (out / "report.md").read_text()


def test_a_bags_wrench_topic_is_the_excitation(tmp_path: Path) -> None:
    """Measured run and excitation from one bag (Imu and WrenchStamped topics, as the node and
    a force sensor's driver record them): the force is read as a WrenchStamped's force, not
    refused as "not an Imu"; the 300 Hz resonance of the test above is found in its FRF."""
    rate = 2000.0
    rng = np.random.default_rng(5)
    force = rng.normal(0, 100.0, int(8 * rate))
    b, a = scipy.signal.iirpeak(300.0, 10.0, fs=rate)
    response = scipy.signal.lfilter(b, a, force) / 58.0
    t = 1.0 + np.arange(force.size) / rate
    bag = synthetic_run.write_bag(
        tmp_path / "run", {"accel": (t, response), "position": (t, 0 * t), "force": (t, force)}
    )
    out = tmp_path / "report"
    compare(
        measured=str(bag),
        channel="/worktable/imu",
        excitation=str(bag),
        excitation_channel="/table/wrench",
        frf_band="100:900",
        resolution=2.0,
        out=str(out),
    )
    frf = json.loads((out / "metrics.json").read_text())["frf"]
    assert frf["peak_hz"] == pytest.approx(300, rel=0.02)
    assert frf["coherence_at_peak"] > 0.95


@pytest.mark.slow
@pytest.mark.skipif(
    not MFPT.exists(), reason="the MFPT record (../shared next to the repo) is not on this machine"
)
def test_mfpt_record_report(tmp_path: Path) -> None:
    """A real bearing record: the inner-race passage line about 1 % below 118.9 Hz."""
    out = tmp_path / "mfpt"
    proc = run_cli(
        [
            "--measured",
            str(MFPT),
            "--channel",
            "bearing.gs",
            "--rate-field",
            "bearing.sr",
            "--units",
            "g",
            "--resolution",
            "0.5",
            "--bearing",
            "balls=8,ball_mm=5.969,pitch_mm=31.623,angle_deg=0,shaft_hz=25",
            "--out",
            str(out),
        ]
    )
    assert proc.returncode == 0, proc.stderr
    m = check_report(out, {"measured"})
    bp = m["channels"]["measured"]["ball_passage"]
    assert bp["predicted_hz"] == pytest.approx(118.875, abs=0.01)
    assert -1.5 < bp["error_percent"] < -0.3


@pytest.mark.slow
@pytest.mark.skipif(
    not MFPT.exists(), reason="the MFPT record (../shared next to the repo) is not on this machine"
)
def test_mfpt_envelope_order(tmp_path: Path) -> None:
    """--orders at the record's constant 25 Hz shaft speed: the envelope order spectrum's line
    is the inner-race order 4.755 within 1 %."""
    out = tmp_path / "mfpt_orders"
    compare(
        measured=str(MFPT),
        channel="bearing.gs",
        rate_field="bearing.sr",
        units="g",
        orders=True,
        envelope_band="2000:8000",
        bearing="balls=8,ball_mm=5.969,pitch_mm=31.623,angle_deg=0,shaft_hz=25",
        out=str(out),
    )
    orders = json.loads((out / "metrics.json").read_text())["orders"]
    assert orders["predicted_ball_passage_order"] == pytest.approx(118.875 / 25, rel=1e-4)
    bp = orders["channels"]["measured"]["ball_passage"]
    assert abs(bp["error_percent"]) < 1.0
    assert orders["channels"]["measured"]["envelope_order_peaks"][0]["order"] == pytest.approx(
        bp["order"]
    )
    assert (out / "order_spectrum.png").read_bytes().startswith(PNG)


def _order_log(path: Path, feed_mm_min: np.ndarray, rate: float) -> Path:
    """A log whose line is the screw's ball-passage order at any speed: the acceleration
    sin(order · screw angle), the angle from the feed (lead 16 mm), with the feed as a column."""
    params = load_params()
    order = orders.screw_passage_order(params)
    t = np.arange(feed_mm_min.size) / rate
    angle = orders.screw_angle(t, feed_from_mm_min(feed_mm_min), params.geometry.lead)
    np.savetxt(
        path,
        np.column_stack([t, np.sin(order * angle), feed_mm_min]),
        delimiter=",",
        header="time,acc,feed",
        comments="",
        fmt="%.12g",
    )
    return path


@pytest.mark.slow
@pytest.mark.parametrize("speed", ["--rpm", "--feed-mm-min", "--speed-channel"])
def test_orders_from_each_speed_source(speed: str, tmp_path: Path) -> None:
    """--orders with the shaft speed given as rpm, as a feed, or as a column of the log (a
    ramp 3000 → 12000 mm/min): one line, at the predicted passage order within 1 %."""
    rate, n = 5000.0, 20000
    lead_mm = load_params().geometry.lead * 1e3
    feed = np.full(n, 9000.0) if speed != "--speed-channel" else np.linspace(3000, 12000, n)
    log = _order_log(tmp_path / "log.csv", feed, rate)
    value = {
        "--rpm": [str(9000.0 / lead_mm)],
        "--feed-mm-min": ["9000"],
        "--speed-channel": ["feed", "--speed-units", "mm/min"],
    }[speed]
    out = tmp_path / "out"
    assert (
        main(
            [
                "--measured",
                str(log),
                "--channel",
                "acc",
                "--time-column",
                "time",
                "--orders",
                "--order-resolution",
                "0.1",
                speed,
                *value,
                "--out",
                str(out),
            ]
        )
        == 0
    )
    block = json.loads((out / "metrics.json").read_text())["orders"]
    predicted = block["predicted_ball_passage_order"]
    top = block["channels"]["measured"]["order_peaks"][0]
    assert top["order"] == pytest.approx(predicted, rel=0.01)
    assert top["amplitude"] == pytest.approx(1.0, rel=0.2)
    assert abs(block["channels"]["measured"]["ball_passage"]["error_percent"]) < 1.0


def test_order_bins_finer_than_the_record_are_refused_in_orders(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = _order_log(tmp_path / "log.csv", np.full(5000, 9000.0), 5000.0)  # 9.4 revolutions
    assert (
        main(
            [
                "--measured",
                str(log),
                "--channel",
                "acc",
                "--time-column",
                "time",
                "--orders",
                "--feed-mm-min",
                "9000",
                "--out",
                str(tmp_path / "out"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "revolutions" in err and "orders" in err and "--order-resolution" in err, err


def _imu_bag(path: Path, t: np.ndarray, a: np.ndarray) -> Path:
    from ballscrew_ros.bag.writer import BagWriter

    store = get_typestore(Stores.ROS2_KILTED)
    types = store.types
    vec = types["geometry_msgs/msg/Vector3"]
    with BagWriter(path) as writer:
        writer.add_topic("/worktable/imu", "sensor_msgs/msg/Imu")
        for ti, ai in zip(t, a, strict=True):
            ns = int(round(ti * 1e9))
            msg = types["sensor_msgs/msg/Imu"](
                header=types["std_msgs/msg/Header"](
                    stamp=types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                    frame_id="worktable",
                ),
                orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.zeros(9),
                angular_velocity=vec(x=0.0, y=0.0, z=0.0),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=vec(x=0.0, y=0.0, z=float(ai)),
                linear_acceleration_covariance=np.zeros(9),
            )
            writer.write("/worktable/imu", store.serialize_cdr(msg, "sensor_msgs/msg/Imu"), ns)
    return path


@pytest.mark.slow
def test_two_bags_are_aligned_by_their_timestamps(sim_run: Path, tmp_path: Path) -> None:
    """The twin's bag starts 1.3 s after the sensor's on one clock, and the sensor reads 2.5 ms
    late: the timestamps put them together, the cross-correlation finds the 2.5 ms."""
    t, a = sensor_reading(sim_run)
    epoch = 1_700_000_000.0
    sensor = _imu_bag(tmp_path / "sensor", epoch + t + LAG / SIM_RATE, a)
    t_sim = t[t > 0.1]
    twin = _imu_bag(tmp_path / "twin", epoch + t_sim, a[t > 0.1])
    out = tmp_path / "report"
    compare(measured=str(sensor), sim=str(twin), feed_mm_min=FEED, resolution=5.0, out=str(out))
    c = json.loads((out / "metrics.json").read_text())["comparison"]
    assert c["aligned_by"] == "timestamps+xcorr"
    assert c["start_offset_s"] == pytest.approx(t_sim[0] - t[0] - LAG / SIM_RATE, abs=1e-6)
    assert c["lag_s"] == pytest.approx(LAG / SIM_RATE, abs=1.01 / SIM_RATE)
    assert c["correlation"] > 0.99
    assert c["alignment_warnings"] == [] and c["lag_window_s"] == pytest.approx(0.1)


@pytest.mark.slow  # two recorded bags compared end to end (~11 s)
def test_bags_on_clocks_further_apart_than_the_refine_window_are_flagged(tmp_path: Path) -> None:
    """Issue 22 item 4: the twin's stamps 250 ms behind the sensor's (a start lag the twin once
    had): the ±0.1 s refine cannot reach the match; the slow part of the signal (a 1 Hz sine,
    a quarter of its power, the rest white noise) pulls the correlation peak to the window's
    edge, and the correlation there is low. metrics.json, the summary and report.md say so."""
    rate, shift = 10_000.0, 0.25
    t = np.arange(int(2 * rate)) / rate
    a = np.sin(2 * np.pi * t) + np.sqrt(1.5) * np.random.default_rng(7).standard_normal(t.size)
    epoch = 1_700_000_000.0
    sensor = _imu_bag(tmp_path / "sensor", epoch + t, a)
    twin = _imu_bag(tmp_path / "twin", epoch + t + shift, a)
    out = tmp_path / "report"
    result = compare(
        measured=str(sensor), sim=str(twin), feed_mm_min=FEED, resolution=5.0, out=str(out)
    )
    c = json.loads((out / "metrics.json").read_text())["comparison"]
    assert abs(c["lag_s"]) >= 0.09
    warnings = c["alignment_warnings"]
    assert any("edge of the ±100 ms search window" in w and "--max-lag" in w for w in warnings)
    assert any(w.startswith("correlation after alignment") for w in warnings), warnings
    assert sum(line.startswith("WARNING: ") for line in summary_lines(result)) == len(warnings)
    assert (out / "report.md").read_text().count("**warning**") == len(warnings)


@pytest.mark.slow
def test_empty_file_fails_cleanly_in_a_real_process(tmp_path: Path) -> None:
    (tmp_path / "empty.csv").write_text("")
    proc = run_cli(["--measured", str(tmp_path / "empty.csv"), "--out", str(tmp_path / "o")])
    assert proc.returncode == 2
    assert "empty.csv: empty file" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.slow
def test_unknown_units_are_refused(tmp_path: Path) -> None:
    proc = run_cli(["--measured", "x.csv", "--units", "mg", "--out", str(tmp_path / "o")])
    assert proc.returncode == 2
    assert "invalid choice: 'mg'" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize(
    "case, message",
    [
        ("missing_column", "no channel 'acc'"),
        ("nan", "NaN or infinite"),
        ("too_short", "too short for a resolution of 0.2 Hz"),
        ("bad_band", "band '3000'"),
    ],
)
def test_bad_input(
    case: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t = np.arange(2000) / 1000.0
    x = np.sin(2 * np.pi * 20 * t)
    argv = ["--channel", "acc", "--out", str(tmp_path / "o")]
    if case == "missing_column":
        path = write_csv(tmp_path / "m.csv", t, x, header="time,other")
    else:
        if case == "nan":
            x[100] = np.nan
        path = write_csv(tmp_path / "m.csv", t, x)
    if case == "too_short":
        argv += ["--resolution", "0.2"]
    if case == "bad_band":
        argv += ["--band", "3000"]
    assert main(["--measured", str(path), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ballscrew-compare: error:")
    assert message in err
    assert not (tmp_path / "o" / "metrics.json").exists()


@pytest.mark.parametrize(
    "option, value, message",
    [
        ("--rpm", "nan", "--rpm: nan is not finite"),
        ("--rpm", "inf", "--rpm: inf is not finite"),
        ("--feed-mm-min", "nan", "--feed-mm-min: nan is not finite"),
        ("--common-rate", "nan", "--common-rate: nan is not finite"),
        ("--max-lag", "-1", "--max-lag = -1 s is out of range"),
        ("--max-lag", "nan", "--max-lag: nan is not finite"),
    ],
)
def test_a_speed_lag_or_rate_that_is_not_a_number_is_named(
    option: str, value: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # NaN lines (null in metrics.json) with exit 0, a ValueError traceback, or "no correlation
    # (a constant record?)" before
    t = np.arange(2000) / 1000.0
    path = write_csv(tmp_path / "m.csv", t, np.sin(2 * np.pi * 20 * t))
    out = tmp_path / "o"
    argv = ["--measured", str(path), "--channel", "acc", "--out", str(out), option, value]
    assert main([*argv, "--sim", str(path), "--sim-channel", "acc"]) == 2
    assert f"ballscrew-compare: error: {message}" in capsys.readouterr().err
    assert not out.exists()
