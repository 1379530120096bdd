# SPDX-License-Identifier: Apache-2.0
"""ballscrew-twin end to end on a synthetic measured run made with the model (preload 2000 N,
ζ 0.03, contact stiffness scale 0.85; varying feed with a reversal; band-limited random force on
a constant one; other rates, a time offset, an accelerometer delay and noise), as CSV and as a
bag; the preload given as interference; the stiffness scale identified, and not together with
the preload; and bad input.

One synthetic run serves every test (module fixtures); the figures are drawn with matplotlib's
"fast" style (path simplification), which changes nothing the tests read."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import matplotlib.style
import numpy as np
import pytest
import yaml

from ballscrew_ros.analysis import static_fit
from ballscrew_ros.analysis import synthetic_run as ts
from ballscrew_ros.cli.twin import main
from ballscrew_ros.model.build import build_model
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.sim_outputs import simulate_to_folder
from ballscrew_ros.simulate import Scenario
from ballscrew_ros.units import feed_from_mm_min

PNG = b"\x89PNG\r\n\x1a\n"
RATE = 10_000.0  # the twin's output rate [Hz]: one sample is 0.1 ms


@pytest.fixture(scope="module", autouse=True)
def fast_figures() -> Iterator[None]:
    with matplotlib.style.context("fast"):
        yield


@pytest.fixture(scope="module")
def truth() -> ts.TrueRun:
    return ts.true_run()


@pytest.fixture(scope="module")
def csv_run(truth: ts.TrueRun, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return ts.write_table(tmp_path_factory.mktemp("csv") / "run.csv", ts.table(truth))


@pytest.fixture(scope="module")
def bag_run(truth: ts.TrueRun, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The run as a bag (the project's writer): Imu at 8 kHz, JointState at 1 kHz, WrenchStamped
    at 4 kHz, each stamped on the log's clock."""
    return ts.write_bag(tmp_path_factory.mktemp("bag") / "run_bag", ts.topic_series(truth))


def _params_file(path: Path, values: dict[str, float]) -> Path:
    tree: dict[str, dict[str, float]] = {}
    for key, value in values.items():
        group, name = key.split(".")
        tree.setdefault(group, {})[name] = value
    path.write_text(yaml.safe_dump(tree))
    return path


COMMON = ["--dt", str(ts.DT), "--output-rate", str(RATE)]
#: the preload the fits start from [N] (the shipped one)
START_PRELOAD = 1690.0
CSV_ARGS = [
    "--position-col",
    "pos_mm",
    "--force-col",
    "force_n",
    "--accel-col",
    "acc_g",
    "--units",
    "g",
]


@pytest.fixture(scope="module")
def start_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Starting parameters: the true stiffness scale with the shipped preload as force, or as
    the interference δ0 that gives the shipped force at that scale; the true preload alone."""
    scale = ts.TRUE["contact.stiffness_scale"]
    delta0 = build_model(load_params(overrides={"contact.stiffness_scale": scale})).delta0
    d = tmp_path_factory.mktemp("params")
    return {
        "force": _params_file(d / "force.yaml", {"contact.stiffness_scale": scale}),
        "interference": _params_file(
            d / "interference.yaml",
            {"contact.stiffness_scale": scale, "preload.interference": delta0},
        ),
        "preload": _params_file(
            d / "preload.yaml", {"preload.axial_preload": ts.TRUE["preload.axial_preload"]}
        ),
    }


def _check_run(out: Path) -> dict:
    """What every fitted twin run gives: schema, lag, segments, figures, report."""
    twin = json.loads((out / "twin.json").read_text())
    assert twin["schema"] == "ballscrew_ros.twin/1"
    assert twin["lag_s"] == pytest.approx(ts.ACCEL_DELAY, abs=1.0 / RATE)
    # the segments: the two feeds and the reversal, in mm/min
    feeds = sorted(round(s["feed_mm_min"]) for s in twin["segments"])
    assert feeds == [-3000, 2400, 4800]
    for s in twin["segments"]:
        assert s["simulated_rms"] == pytest.approx(s["measured_rms"], rel=0.15)
    for name in (
        "speed_profile.png",
        "segment_overlay.png",
        "frf.png",
        "order_spectrum.png",
        "spectra_overlay.png",
    ):
        assert (out / name).read_bytes().startswith(PNG)
    report = (out / "report.md").read_text()
    assert "| from [s]" in report and all(key in report for key in twin["fit"])
    zeta = twin["fit"]["damping.zeta"]
    assert zeta["value"] == pytest.approx(0.03, rel=0.15)
    assert 0 < zeta["sigma"] < 0.01
    return twin


def _check_fit(out: Path) -> dict:
    twin = _check_run(out)
    preload = twin["fit"]["preload.axial_preload"]
    assert preload["value"] == pytest.approx(2000.0, rel=0.05)
    assert 0 < preload["sigma"] < 200
    assert preload["start"] == pytest.approx(START_PRELOAD, rel=1e-9)
    fitted = load_params(out / "params.yaml")  # the simulator and the node accept it
    assert fitted.preload.axial_preload == pytest.approx(preload["value"])
    assert fitted.preload.interference is None
    assert fitted.contact.stiffness_scale == ts.TRUE["contact.stiffness_scale"]  # --params kept
    return twin


@pytest.mark.slow
def test_csv_fit_recovers_preload_and_damping(
    csv_run: Path, start_files: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "twin"
    assert (
        main(
            [
                "--measured",
                str(csv_run),
                *CSV_ARGS,
                "--params",
                str(start_files["force"]),
                "--fit",
                "damping,preload",
                "--out",
                str(out),
                *COMMON,
            ]
        )
        == 0
    )
    twin = _check_fit(out)
    series = np.genfromtxt(out / "twin_timeseries.csv", delimiter=",", names=True, skip_header=1)
    assert series["t"][0] == pytest.approx(ts.T0 + ts.ACCEL_DELAY, abs=1e-3)  # the log's clock
    orders = twin["metrics"]["orders"]
    assert orders["predicted_ball_passage_order"] > 0


@pytest.mark.slow
def test_bag_fit_from_interference_reports_the_preload_force(
    bag_run: Path, start_files: dict[str, Path], tmp_path: Path
) -> None:
    """Starting parameters give the preload as preload.interference: the fit is still of the
    force preload.axial_preload [N], and params.yaml holds that form alone."""
    out = tmp_path / "twin"
    assert (
        main(
            [
                "--measured",
                str(bag_run),
                "--position-topic",
                "/joint_states",
                "--position-units",
                "m",
                "--force-topic",
                "/table/wrench",
                "--accel-topic",
                "/worktable/imu",
                "--fit",
                "damping,preload",
                "--params",
                str(start_files["interference"]),
                "--out",
                str(out),
                *COMMON,
            ]
        )
        == 0
    )
    twin = _check_fit(out)
    assert "preload.interference" not in twin["fit"]
    written = yaml.safe_load((out / "params.yaml").read_text())
    assert set(written["preload"]) == {"axial_preload"}


@pytest.mark.slow
def test_stiffness_scale_recovered(
    csv_run: Path, start_files: dict[str, Path], tmp_path: Path
) -> None:
    """contact.stiffness_scale from 1 to the true 0.85, with the true preload given. The
    tolerance 2.5 % is the issue's 5 % on the preload carried to the scale (the resonance sees
    s^{2/3} F_p^{1/3}, so a relative error of F_p maps to half of it in s); the fit's σ is
    about 0.6 %, so that is some 4σ."""
    out = tmp_path / "twin"
    assert (
        main(
            [
                "--measured",
                str(csv_run),
                *CSV_ARGS,
                "--params",
                str(start_files["preload"]),
                "--fit",
                "damping,stiffness_scale",
                "--out",
                str(out),
                *COMMON,
            ]
        )
        == 0
    )
    twin = _check_run(out)
    scale = twin["fit"]["contact.stiffness_scale"]
    assert scale["start"] == 1.0
    assert scale["value"] == pytest.approx(ts.TRUE["contact.stiffness_scale"], rel=0.025)
    assert 0 < scale["sigma"] < 0.02
    fitted = load_params(out / "params.yaml")
    assert fitted.contact.stiffness_scale == pytest.approx(scale["value"])
    assert fitted.preload.axial_preload == ts.TRUE["preload.axial_preload"]


@pytest.mark.slow
def test_preload_and_stiffness_scale_not_separable(
    csv_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The FRF sees the contact only through s^{2/3} F_p^{1/3}: fitting both gives no numbers
    but a message, exit 2, and nothing written."""
    out = tmp_path / "twin"
    assert (
        main(
            [
                "--measured",
                str(csv_run),
                *CSV_ARGS,
                "--fit",
                "preload,stiffness_scale",
                "--out",
                str(out),
                *COMMON,
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "cannot identify preload.axial_preload and contact.stiffness_scale separately" in err
    assert "Traceback" not in err and not (out / "twin.json").exists()


@pytest.mark.slow
def test_params_from_the_out_folder_are_the_start_not_lost(
    csv_run: Path, start_files: dict[str, Path], tmp_path: Path
) -> None:
    """--params OUT/params.yaml (a calibration's, or an earlier twin's, refined in its folder):
    the file was deleted before it was read, the run failed with exit 2 and the file was gone."""
    out = tmp_path / "twin"
    out.mkdir()
    params = out / "params.yaml"
    params.write_bytes(start_files["force"].read_bytes())
    args = ["--measured", str(csv_run), *CSV_ARGS, "--params", str(params), "--fit", "damping"]
    assert main([*args, "--out", str(out), *COMMON]) == 0
    fitted = load_params(params)
    assert fitted.contact.stiffness_scale == ts.TRUE["contact.stiffness_scale"]  # the start's
    assert fitted.damping.zeta == pytest.approx(0.03, rel=0.15)


@pytest.mark.slow
def test_true_parameters_correlate(csv_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "twin"
    params = _params_file(tmp_path / "true.yaml", ts.TRUE)
    band = f"{ts.F_BAND[0]:g}:{ts.F_BAND[1]:g}"  # the spectral distance where the force is
    assert (
        main(
            [
                "--measured",
                str(csv_run),
                *CSV_ARGS,
                "--params",
                str(params),
                "--out",
                str(out),
                "--band",
                band,
                *COMMON,
            ]
        )
        == 0
    )
    twin = json.loads((out / "twin.json").read_text())
    assert twin["metrics"]["comparison"]["correlation"] > 0.95
    assert twin["metrics"]["comparison"]["distance_band_hz"] == list(ts.F_BAND)
    assert twin["metrics"]["comparison"]["spectral_distance_db"] < 3.0  # 1.4 dB (sensor noise)
    assert twin["fit"] is None and not (out / "params.yaml").exists()
    assert all(s["correlation"] > 0.95 for s in twin["segments"])
    # each segment analysed as a record: spectra at a bin its length allows, the same
    # strongest line measured and simulated, the ball-passage line predicted at its feed
    for s in twin["segments"]:
        m, sim = s["metrics"]["measured"], s["metrics"]["simulated"]
        assert s["resolution_hz"] >= 0.99 * 2.0 / (s["t_end"] - s["t_start"])
        assert m["welch_resolution_hz"] == pytest.approx(s["resolution_hz"], rel=0.01)
        assert m["welch_peaks"][0]["hz"] == pytest.approx(
            sim["welch_peaks"][0]["hz"], abs=2 * s["resolution_hz"]
        )
        assert m["ball_passage"]["predicted_hz"] == pytest.approx(s["ball_passage_hz"])
        assert s["spectral_distance_db"] < 3.0  # 1.4–1.7 dB
        # the characteristic lines at the segment's feed, the nut line its passage line
        lines = {line["name"]: line for line in s["characteristic_lines"]["lines"]}
        assert lines["nut_passage_hz"]["predicted_hz"] == pytest.approx(
            s["ball_passage_hz"], rel=1e-12
        )
        assert lines["screw_hz"]["predicted_hz"] == pytest.approx(
            abs(s["feed_m_s"]) / 0.016, rel=1e-12
        )
        assert set(lines["screw_hz"]["envelope"]) == {"measured", "simulated"}
    assert "### Characteristic lines (predicted)" in (out / "report.md").read_text()


@pytest.mark.slow
def test_slip_recovered_from_the_ball_passage_order(tmp_path: Path) -> None:
    """A constant-feed run made with slip 0.97 (24 m/min at 2 kN for 0.5 s: 12.5 screw
    revolutions, the passage line 3 % below the pure-rolling order): --fit slip finds the line
    in the envelope order spectrum and gives the slip back within 1 % (σ ≈ 1.2 %)."""
    v = feed_from_mm_min(24000.0)
    scenario = Scenario(
        params=load_params(overrides={"integrator.dt": ts.DT, "contact.slip_factor": 0.97}),
        feed_velocity=v,
        load=Load.axial(force=2000.0),
        duration=0.5,
        output_period=1.0 / RATE,
    )
    simulate_to_folder(scenario, tmp_path / "sim")
    data = np.load(tmp_path / "sim" / "timeseries.npz")
    log = tmp_path / "log.csv"
    np.savetxt(
        log,
        np.column_stack(
            [data["t"], 1e3 * v * data["t"], data["a_z_w"] + data["feed_acceleration"]]
        ),
        delimiter=",",
        header="time,pos_mm,acc",
        comments="",
        fmt="%.12g",
    )
    out = tmp_path / "twin"
    assert (
        main(
            [
                "--measured",
                str(log),
                "--time-col",
                "time",
                "--position-col",
                "pos_mm",
                "--accel-col",
                "acc",
                "--fit",
                "slip",
                "--out",
                str(out),
                *COMMON,
            ]
        )
        == 0
    )
    twin = json.loads((out / "twin.json").read_text())
    slip = twin["fit"]["contact.slip_factor"]
    assert slip["value"] == pytest.approx(0.97, rel=0.01)
    assert 0 < slip["sigma"] < 0.02 and abs(slip["value"] - 0.97) < 2 * slip["sigma"]
    assert load_params(out / "params.yaml").contact.slip_factor == pytest.approx(slip["value"])
    assert (out / "params.yaml").read_text().startswith("# Fitted by ballscrew-twin;")
    assert "ball-passage order" in (out / "report.md").read_text()


def test_slip_fit_without_a_passage_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--fit slip on a run whose accelerometer reads zeros: its envelope order spectrum has no
    line near the predicted order, and that is the error (it was a NaN slip factor, refused
    by the parameter check as "nan is not finite")."""
    t = np.arange(int(0.5 * RATE)) / RATE
    log = tmp_path / "log.csv"
    np.savetxt(
        log,
        np.column_stack([t, 1e3 * 0.4 * t, np.zeros_like(t)]),
        delimiter=",",
        header="time,pos_mm,acc",
        comments="",
        fmt="%.12g",
    )
    out = tmp_path / "twin"
    args = ["--measured", str(log), "--time-col", "time", "--position-col", "pos_mm"]
    args += ["--accel-col", "acc", "--fit", "slip", "--out", str(out), *COMMON]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--fit slip: no ball-passage line in the envelope order spectrum" in err, err
    assert "Traceback" not in err and not (out / "twin.json").exists()


@pytest.mark.slow
def test_a_sensor_reading_a_constant_over_a_segment(tmp_path: Path) -> None:
    """A standstill where the accelerometer reads digital zeros, then a feed: that segment's
    comparison is null (there is nothing to correlate), the other one is computed."""
    rate = 10_000.0
    t = np.arange(int(0.6 * rate)) / rate
    v = np.where(t < 0.25, 0.0, 0.1)
    pos_mm = 1e3 * np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / rate)])
    acc = np.where(t < 0.25, 0.0, 0.01 * np.random.default_rng(0).normal(size=t.size))
    log = tmp_path / "log.csv"
    np.savetxt(
        log,
        np.column_stack([t, pos_mm, acc]),
        delimiter=",",
        header="time,pos_mm,acc",
        comments="",
        fmt="%.12g",
    )
    out = tmp_path / "twin"
    assert (
        main(
            [
                "--measured",
                str(log),
                "--time-col",
                "time",
                "--position-col",
                "pos_mm",
                "--accel-col",
                "acc",
                "--out",
                str(out),
                *COMMON,
            ]
        )
        == 0
    )
    still, moving = json.loads((out / "twin.json").read_text())["segments"]
    assert still["feed_mm_min"] == pytest.approx(0.0, abs=1.0)
    assert still["correlation"] is None and still["metrics"]["comparison"] is None
    assert moving["feed_mm_min"] == pytest.approx(6000.0, rel=1e-3)
    assert moving["correlation"] is not None and moving["metrics"]["comparison"] is not None


@pytest.mark.slow
def test_static_test_fitted_first(csv_run: Path, tmp_path: Path) -> None:
    """--static-test: a load–deflection test made by the model with the true contact (0.05 µm
    noise; 5 loads at 3 preload settings, kept small for time: σ ≈ 0.3 % on the scale and 0.8 %
    on the preload, hence 2 %) gives contact.stiffness_scale and the preload before the run is
    simulated; the twin with them matches the run, and params.yaml carries them."""
    truth = load_params(overrides=ts.TRUE)
    factors = np.repeat([0.5, 1.0, 2.0], 5)
    rows = static_fit.synthetic_test(
        truth, np.tile(np.linspace(-20e3, 20e3, 5), 3), preload_factor=factors, noise_um=0.05
    )
    test = _csv(
        tmp_path / "static.csv",
        {"force_n": rows.force, "z_um": rows.z * 1e6, "preload_factor": factors},
    )
    out = tmp_path / "twin"
    params = _params_file(tmp_path / "zeta.yaml", {"damping.zeta": ts.TRUE["damping.zeta"]})
    assert (
        main(
            [
                "--measured",
                str(csv_run),
                *CSV_ARGS,
                "--params",
                str(params),
                "--static-test",
                str(test),
                "--out",
                str(out),
                *COMMON,
            ]
        )
        == 0
    )
    twin = json.loads((out / "twin.json").read_text())
    static = twin["static_fit"]
    assert static["source"] == "static.csv" and static["rows"] == 15
    assert static["contact.stiffness_scale"]["start"] == 1.0
    assert static["contact.stiffness_scale"]["value"] == pytest.approx(
        ts.TRUE["contact.stiffness_scale"], rel=0.02
    )
    assert static["preload.axial_preload"]["value"] == pytest.approx(
        ts.TRUE["preload.axial_preload"], rel=0.02
    )
    assert 0 < static["preload.axial_preload"]["sigma"] < 40
    assert twin["fit"] is None
    assert twin["metrics"]["comparison"]["correlation"] > 0.95
    fitted = load_params(out / "params.yaml")
    scale = static["contact.stiffness_scale"]["value"]
    assert fitted.contact.stiffness_scale == pytest.approx(scale)
    assert fitted.preload.axial_preload == pytest.approx(static["preload.axial_preload"]["value"])
    assert fitted.damping.zeta == ts.TRUE["damping.zeta"]


@pytest.mark.slow
def test_static_test_bad_input(
    csv_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    test = _csv(
        tmp_path / "static.csv",
        {"force_n": np.array([1e3, 2e3, 3e3]), "z_mm": np.array([1.0, 2.0, 3.0])},
    )
    assert (
        main(
            [
                "--measured",
                str(csv_run),
                *CSV_ARGS,
                "--static-test",
                str(test),
                "--out",
                str(tmp_path / "o"),
                *COMMON,
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "static.csv" in err and "missing column 'z_um'" in err, err


def _csv(path: Path, columns: dict[str, np.ndarray]) -> Path:
    np.savetxt(
        path,
        np.column_stack(list(columns.values())),
        delimiter=",",
        header=",".join(columns),
        comments="",
        fmt="%.12g",
    )
    return path


def _bad_tables(tmp_path: Path) -> dict[str, tuple[Path, list[str], str]]:
    t = np.arange(2000) / 1000.0
    good = {"time": t, "acc": np.sin(300 * t), "pos": 10 * t, "force": np.cos(200 * t)}
    back = dict(good, time=np.concatenate([t[:500], t[500:] - 0.3]))
    nan = dict(good, force=np.full(t.size, np.nan))
    cols = ["--position-col", "pos", "--force-col", "force", "--accel-col", "acc"]
    return {
        "backwards": (_csv(tmp_path / "back.csv", back), cols, "not strictly increasing"),
        "missing": (
            _csv(tmp_path / "good.csv", good),
            ["--position-col", "pos", "--accel-col", "accel_z"],
            "no channel 'accel_z'",
        ),
        "all_nan": (_csv(tmp_path / "nan.csv", nan), cols, "'force'"),
    }


@pytest.mark.parametrize("case", ["backwards", "missing", "all_nan"])
def test_bad_table_input(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, cols, message = _bad_tables(tmp_path)[case]
    assert main(["--measured", str(path), *cols, "--out", str(tmp_path / "o"), *COMMON]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ballscrew-twin: error:") and message in err, err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "option, value, message",
    [
        ("--output-rate", "nan", "--output-rate: nan is not finite"),
        ("--output-rate", "-5", "--output-rate = -5 Hz is out of range (0, inf] Hz"),
        ("--motion-cutoff", "0", "--motion-cutoff = 0 Hz is out of range (0, inf] Hz"),
        ("--max-lag", "-1", "--max-lag = -1 s is out of range [0, inf] s"),
        ("--order-resolution", "nan", "--order-resolution: nan is not finite"),
    ],
)
def test_a_rate_cutoff_lag_or_bin_out_of_range_is_named(
    option: str, value: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # a ValueError traceback, "no correlation (a constant record?)", or a run at every
    # integrator step or without its order spectrum with exit 0, before
    t = np.arange(2000) / 1000.0
    path = _csv(tmp_path / "run.csv", {"time": t, "acc": np.sin(300 * t), "pos": 10 * t})
    cols = ["--position-col", "pos", "--accel-col", "acc"]
    out = tmp_path / "o"
    assert main(["--measured", str(path), *cols, "--out", str(out), *COMMON, option, value]) == 2
    assert f"ballscrew-twin: error: {message}" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
def test_short_accelerometer_log(
    truth: ts.TrueRun, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A bag whose Imu stops half-way through the motion."""
    series = ts.topic_series(truth)
    t, a = series["accel"]
    series["accel"] = (t[: t.size // 2], a[: t.size // 2])
    bag = ts.write_bag(tmp_path / "short_bag", series)
    assert (
        main(
            [
                "--measured",
                str(bag),
                "--position-topic",
                "/joint_states",
                "--position-units",
                "m",
                "--accel-topic",
                "/worktable/imu",
                "--out",
                str(tmp_path / "o"),
                *COMMON,
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "acceleration channel" in err and "less than the motion" in err, err


@pytest.mark.slow
def test_bad_bag_input(bag_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    base = [
        "--measured",
        str(bag_run),
        "--position-topic",
        "/joint_states",
        "--position-units",
        "m",
        "--accel-topic",
        "/worktable/imu",
        "--out",
        str(tmp_path / "o"),
        *COMMON,
    ]
    assert main([*base, "--force-topic", "/empty/wrench"]) == 2
    err = capsys.readouterr().err
    assert "/empty/wrench" in err and "no messages" in err, err
    assert main([*base, "--force-topic", "/nothing"]) == 2
    assert "no topic '/nothing'" in capsys.readouterr().err


@pytest.mark.slow
def test_bad_input_in_a_real_process(tmp_path: Path) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ballscrew_ros.cli.twin",
            "--measured",
            str(tmp_path / "absent.csv"),
            "--position-col",
            "p",
            "--accel-col",
            "a",
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "absent.csv" in proc.stderr and "Traceback" not in proc.stderr


def _steady_feed_log(path: Path, rate: float = 10_000.0) -> Path:
    """0.5 s of a feed ramping to 3 m/min in 50 ms and holding it, a noisy accelerometer."""
    t = np.arange(int(0.5 * rate)) / rate
    v = 0.05 * np.clip(t / 0.05, 0.0, 1.0)
    pos_mm = 1e3 * np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / rate)])
    acc = 0.01 * np.random.default_rng(3).normal(size=t.size)
    np.savetxt(
        path,
        np.column_stack([t, pos_mm, acc]),
        delimiter=",",
        header="time,pos_mm,acc",
        comments="",
        fmt="%.12g",
    )
    return path


@pytest.mark.slow
def test_servo_settings_reach_the_twins_drive(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 20: --set drive.model=servo --set servo.* as in ballscrew-program run. The twin's
    session runs the cascade with those settings: a proportional-only velocity loop
    (servo.velocity_integral_time=0) holds the measured feed with the velocity error
    e = T/K_p its friction torque needs, the PI loop takes it out; the output period is whole
    drive cycles. A servo.* setting without drive.model=servo is refused, naming it."""
    from ballscrew_ros.analysis import measured_run, twin
    from ballscrew_ros.node_settings import default_cascade

    log = _steady_feed_log(tmp_path / "log.csv")
    cols = ["--time-col", "time", "--position-col", "pos_mm", "--accel-col", "acc"]
    assert (
        main(
            [
                "--measured",
                str(log),
                *cols,
                "--out",
                str(tmp_path / "refused"),
                "--set",
                "servo.kv=10",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "servo.kv" in err and "drive.model=servo" in err, err
    assert (
        main(
            [
                "--measured",
                str(log),
                *cols,
                "--out",
                str(tmp_path / "servo"),
                "--dt",
                "1e-4",
                "--output-rate",
                "2000",
                "--set",
                "drive.model=servo",
                "--set",
                "servo.cycle=5e-4",
                "--set",
                "servo.velocity_gain=2.5",
            ]
        )
        == 0
    )
    assert (tmp_path / "servo" / "twin.json").is_file()
    run = measured_run.load_run(
        log, measured_run.RunChannels(accel="acc", position="pos_mm", time_column="time")
    )
    params = load_params(overrides={"integrator.dt": 1e-4, "drive.model": "servo"})
    steady = {}
    for ti in (0.0, 0.008):
        cascade = default_cascade(
            {"servo.cycle": 5e-4, "servo.velocity_gain": 2.5, "servo.velocity_integral_time": ti}
        )
        sim = twin.simulate(params, run, twin.TwinSettings(rate=3000.0, cascade=cascade))
        np.testing.assert_allclose(np.diff(sim.t), 5e-4, rtol=1e-9)  # 1/3000 s → one cycle
        tail = sim.t > sim.t[-1] - 0.2
        steady[ti] = (
            sim.samples.velocity_error[tail].mean(),
            sim.samples.motor_torque[tail].mean(),
        )
    error, torque = steady[0.0]
    assert torque > 0.3  # N·m: friction at 3 m/min
    assert error == pytest.approx(torque / 2.5, rel=1e-3)
    assert abs(steady[0.008][0]) < 1e-3 * abs(error)


@pytest.mark.slow
def test_measured_motor_torque_compared_with_the_drive(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 20 item 4: a motor torque (or current, × K_t) channel against the twin's servo
    drive. The "measured" run is the servo model's own (3 m/min from rest): the twin gives the
    segment's mean torque back within 2 %; with drive.friction_coulomb 0.1 → 0.5 N·m its
    simulated mean rises by the 0.4 N·m the Coulomb term adds at a steady feed. Kinematic: a
    clear refusal."""
    from ballscrew_ros.node_settings import default_cascade
    from ballscrew_ros.simulate import run_scenario

    params = load_params(overrides={"integrator.dt": 1e-4, "drive.model": "servo"})
    s = run_scenario(
        Scenario(
            params=params,
            feed_velocity=feed_from_mm_min(3000.0),
            duration=0.6,
            output_period=5e-4,
            cascade=default_cascade({"servo.cycle": 5e-4}),
        )
    ).samples
    k_t = params.drive.torque_constant
    acc = s.feed_acceleration + s.a[:, 2] + 0.01 * np.random.default_rng(5).normal(size=len(s))
    log = tmp_path / "log.csv"
    np.savetxt(
        log,
        np.column_stack(
            [
                s.t,
                1e3 * (s.nut_position + s.q[:, 2] - 0.5 * params.geometry.screw_length),
                acc,
                s.motor_torque,
                s.motor_torque / k_t,
            ]
        ),
        delimiter=",",
        header="time,pos_mm,acc,torque_nm,current_a",
        comments="",
        fmt="%.12g",
    )
    base = [
        "--measured",
        str(log),
        "--time-col",
        "time",
        "--position-col",
        "pos_mm",
        "--accel-col",
        "acc",
        "--dt",
        "1e-4",
        "--output-rate",
        "2000",
    ]
    servo = ["--set", "drive.model=servo", "--set", "servo.cycle=5e-4"]
    assert main([*base, "--torque-col", "torque_nm", "--out", str(tmp_path / "kin")]) == 2
    assert "drive.model=servo" in capsys.readouterr().err
    means = {}
    for name, extra in (
        ("torque", ["--torque-col", "torque_nm"]),
        ("current", ["--torque-col", "current_a", "--torque-units", "A"]),
        ("coulomb", ["--torque-col", "torque_nm", "--set", "drive.friction_coulomb=0.5"]),
    ):
        out = tmp_path / name
        assert main([*base, *servo, *extra, "--out", str(out)]) == 0
        motor = json.loads((out / "twin.json").read_text())["motor_torque"]
        (seg,) = [x for x in motor["segments"] if x["feed_mm_min"] > 2900]
        means[name] = (seg["measured_mean"], seg["simulated_mean"])
    measured, simulated = means["torque"]
    assert measured > 0.5  # N·m: friction at 3 m/min
    assert simulated == pytest.approx(measured, rel=0.02)
    assert means["current"][0] == pytest.approx(measured, rel=1e-9)
    assert means["coulomb"][0] == pytest.approx(measured, rel=1e-9)
    assert means["coulomb"][1] - simulated == pytest.approx(0.4, rel=0.05)
    assert "motor torque: measured mean" in capsys.readouterr().out


#: the motor friction of the synthetic servo run the friction fit is to find [N m s/rad, N m]
TRUE_VISCOUS, TRUE_COULOMB = 2e-3, 0.3


def _servo_friction_log(path: Path, feeds: tuple[float, ...]) -> Path:
    """A run of the servo model at TRUE_VISCOUS / TRUE_COULOMB: 0.25 s at each feed [m/s]
    (the velocity loop's ramps between), its table position, a noisy accelerometer and the
    motor torque, as a measured log."""
    from ballscrew_ros.node_settings import default_cascade
    from ballscrew_ros.session import AxisCommand, Samples, Session

    params = load_params(
        overrides={
            "integrator.dt": 1e-4,
            "drive.model": "servo",
            "drive.friction_viscous": TRUE_VISCOUS,
            "drive.friction_coulomb": TRUE_COULOMB,
        }
    )
    session = Session(params, output_period=5e-4, cascade=default_cascade({"servo.cycle": 5e-4}))
    parts = []
    for feed in feeds:
        session.set_command(AxisCommand(feed_velocity=feed))
        parts.append(session.advance(500))
    s = Samples.concat(parts)
    acc = s.feed_acceleration + s.a[:, 2] + 0.01 * np.random.default_rng(7).normal(size=len(s))
    position = s.nut_position + s.q[:, 2] - 0.5 * params.geometry.screw_length
    np.savetxt(
        path,
        np.column_stack([s.t, 1e3 * position, acc, s.motor_torque]),
        delimiter=",",
        header="time,pos_mm,acc,torque_nm",
        comments="",
        fmt="%.12g",
    )
    return path


@pytest.mark.slow
def test_motor_friction_fitted_from_the_measured_torque(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 20: --fit drive.friction_viscous,drive.friction_coulomb from a measured motor
    torque, by linear least squares of (measured − the twin's torque without them) on
    [ω, tanh(ω/ω_ε)] over the constant-feed segments. On a servo-model run at c_v = 2e-3
    N·m·s/rad, T_c = 0.3 N·m (three feeds, one reversed) from the defaults (5e-4, 0.1): both
    within 5 % and 3 σ, in twin.json and params.yaml, and the twin with them matches the
    measured segment means. One feed only cannot separate them, and without a torque channel
    the fit is refused: each a clear message, exit 2."""
    log = _servo_friction_log(tmp_path / "log.csv", (0.05, 0.015, -0.03))
    base = [
        "--measured",
        str(log),
        "--time-col",
        "time",
        "--position-col",
        "pos_mm",
        "--accel-col",
        "acc",
        "--dt",
        "1e-4",
        "--output-rate",
        "2000",
        "--set",
        "drive.model=servo",
        "--set",
        "servo.cycle=5e-4",
        "--fit",
        "drive.friction_viscous,drive.friction_coulomb",
    ]
    out = tmp_path / "fit"
    assert main([*base, "--torque-col", "torque_nm", "--out", str(out)]) == 0
    entry = json.loads((out / "twin.json").read_text())
    fit = entry["fit"]
    for key, true, start in (
        ("drive.friction_viscous", TRUE_VISCOUS, 5e-4),
        ("drive.friction_coulomb", TRUE_COULOMB, 0.1),
    ):
        assert fit[key]["start"] == pytest.approx(start)
        assert fit[key]["value"] == pytest.approx(true, rel=0.05), fit
        assert abs(fit[key]["value"] - true) < 3 * fit[key]["sigma"] + 1e-3 * true, fit
        assert 0 < fit[key]["sigma"] < 0.1 * true
    drive = yaml.safe_load((out / "params.yaml").read_text())["drive"]
    assert drive["friction_viscous"] == pytest.approx(fit["drive.friction_viscous"]["value"])
    assert drive["friction_coulomb"] == pytest.approx(fit["drive.friction_coulomb"]["value"])
    segments = [s for s in entry["motor_torque"]["segments"] if abs(s["feed_mm_min"]) > 500]
    assert len(segments) == 3
    for seg in segments:
        assert seg["simulated_mean"] == pytest.approx(seg["measured_mean"], rel=0.02), seg
    assert "fit drive.friction_coulomb = " in capsys.readouterr().out
    one_feed = _servo_friction_log(tmp_path / "one.csv", (0.05,))
    assert (
        main(
            [
                *base[:1],
                str(one_feed),
                *base[2:],
                "--torque-col",
                "torque_nm",
                "--out",
                str(tmp_path / "one"),
            ]
        )
        == 2
    )
    assert "at least two different feeds" in capsys.readouterr().err
    assert main([*base, "--out", str(tmp_path / "none")]) == 2
    assert "needs a measured motor torque" in capsys.readouterr().err


def test_friction_least_squares_and_its_refusals() -> None:
    """motor_channel.fit_friction alone: c_v ω + T_c tanh(ω/ω_ε) plus noise of σ_n at two
    speeds gives both back within 4 σ, σ near σ_n/√n-scaled; one speed, no rows, or a negative
    result are refused with what is wrong (one speed and a motor at rest by fitting.covariance,
    the FRF and the static fits' check); one key alone at one speed is fine."""
    from ballscrew_ros.analysis.motor_channel import FRICTION_KEYS, fit_friction
    from ballscrew_ros.analysis.signals import AnalysisError

    params = load_params()
    rng = np.random.default_rng(11)
    omega = np.r_[np.full(400, 20.0), np.full(400, -8.0)] + 0.01 * rng.normal(size=800)
    torque = 2e-3 * omega + 0.3 * np.tanh(omega / params.drive.friction_smoothing)
    noisy = torque + 0.01 * rng.normal(size=omega.size)
    viscous, coulomb = fit_friction(list(FRICTION_KEYS), params, omega, noisy)
    for v, true in ((viscous, 2e-3), (coulomb, 0.3)):
        assert abs(v.value - true) < 4 * v.sigma and 0 < v.sigma < 0.05 * true, v
    assert (viscous.start, coulomb.start) == (
        params.drive.friction_viscous,
        params.drive.friction_coulomb,
    )
    both = "cannot identify drive.friction_viscous, drive.friction_coulomb from the "
    with pytest.raises(AnalysisError) as one_speed:  # ω ∝ tanh(ω/ω_ε): rank 1
        fit_friction(list(FRICTION_KEYS), params, np.full(100, 20.0), np.full(100, 0.34))
    assert str(one_speed.value) == (
        both + "constant-feed segments: their motor speeds determine only 1 combination(s) of "
        "them; the viscous and the Coulomb term need at least two different feeds (or a reversal)"
    )
    with pytest.raises(AnalysisError, match="^" + both + ".*: 0 row.*need at least 3$"):
        fit_friction(list(FRICTION_KEYS), params, np.zeros(0), np.zeros(0))
    with pytest.raises(  # the data do not depend on c_v: the motor stood still
        AnalysisError,
        match="^cannot identify drive.friction_viscous from .*: the motor torque there does "
        "not depend on it",
    ):
        fit_friction(["drive.friction_viscous"], params, np.zeros(100), np.full(100, 0.1))
    with pytest.raises(AnalysisError, match="drive.friction_coulomb = -0.3 .* is negative"):
        fit_friction(list(FRICTION_KEYS), params, omega, 2e-3 * omega - 0.3 * np.sign(omega))
    (only,) = fit_friction(
        ["drive.friction_coulomb"], params, np.full(100, 20.0), np.full(100, 0.3)
    )
    assert only.value == pytest.approx(0.3, rel=1e-9)
