# SPDX-License-Identifier: Apache-2.0
"""Calibration from synthetic measurements with known damping, slip and resonance: the fitted
values come back within the tolerances stated in each test, and the written YAML loads; through
the library (analysis/calibration_run.py), and as a command for what it prints and its errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from ballscrew_ros.analysis import calibrate
from ballscrew_ros.analysis.calibration_run import HammerInputs, ResonanceInputs, run_calibration
from ballscrew_ros.analysis.metrics import screw_prediction
from ballscrew_ros.cli.calibrate import main
from ballscrew_ros.params import ModelParams, load_params

RATE = 5000.0


def write_csv(path: Path, x: np.ndarray, rate: float = RATE) -> Path:
    np.savetxt(
        path,
        np.column_stack([np.arange(x.size) / rate, x]),
        delimiter=",",
        header="t,a",
        comments="",
        fmt="%.9g",
    )
    return path


def sdof_acceleration(force: np.ndarray, hz: float, zeta: float, rate: float) -> np.ndarray:
    """Acceleration of a single-DOF oscillator driven by ``force`` (exact pole locations:
    zero-order-hold discretisation)."""
    w = 2 * math.pi * hz
    num, den, _ = scipy.signal.cont2discrete(
        ([1.0, 0.0, 0.0], [1.0, 2 * zeta * w, w * w]), 1.0 / rate, method="zoh"
    )
    return scipy.signal.lfilter(num[0], den, force)


def decay(
    hz: float, zeta: float, rate: float, duration: float, noise: float, seed: int
) -> np.ndarray:
    """A hammer response: 0.1 s of quiet, then e^(−ζωt) sin(ω_d t), plus white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * rate)) / rate
    w = 2 * math.pi * hz
    x = np.where(
        t >= 0.1,
        np.exp(-zeta * w * (t - 0.1)) * np.sin(w * math.sqrt(1 - zeta**2) * (t - 0.1)),
        0.0,
    )
    return x + rng.normal(0, noise, t.size)


# -- the model's axial mode -------------------------------------------------------------------


def test_axial_mode_matches_model_md(params: ModelParams) -> None:
    """MODEL.md §8: about 2400 rad/s at ξ = 0.5 and 2990 rad/s at ξ = 0.25 (±2 %); modal
    damping ≈ 0.029 for damping.zeta = 0.05 (±0.001)."""
    mode = calibrate.axial_mode(params, 0.5)
    assert 2 * math.pi * mode.frequency_hz == pytest.approx(2400, rel=0.02)
    assert mode.modal_damping == pytest.approx(0.029, abs=1e-3)
    assert mode.table_fraction > 0.5
    assert 2 * math.pi * calibrate.axial_mode(params, 0.25).frequency_hz == pytest.approx(
        2990, rel=0.02
    )


# -- hammer -----------------------------------------------------------------------------------


def test_half_power_on_an_analytic_frf() -> None:
    """An exact single-DOF accelerance, ζ = 0.03: half-power ζ within 1 %, the fit within 0.1 %."""
    f = np.linspace(0, 1000, 20001)
    r = f / 380.0
    mag = r**2 / np.sqrt((1 - r**2) ** 2 + (2 * 0.03 * r) ** 2)
    hp = calibrate.half_power_damping(f, mag, (200, 600))
    assert hp.zeta.value == pytest.approx(0.03, rel=0.01)
    assert hp.zeta_fit == pytest.approx(0.03, rel=1e-3)
    assert hp.peak_fit.value == pytest.approx(380, rel=1e-4)


@pytest.mark.parametrize("zeta, seed", [(0.01, 0), (0.05, 1)])
def test_hammer_impulse_response_with_noise(zeta: float, seed: int) -> None:
    """Noise at 1 % of the first peak: ζ within 4 %, with a non-zero uncertainty."""
    x = decay(380.0, zeta, 10_000.0, 2.0, 0.01, seed)
    hp = calibrate.hammer_damping(x, 10_000.0, None, (200, 600))
    assert hp.zeta.value == pytest.approx(zeta, rel=0.04)
    assert 0 < hp.zeta.sigma < 0.2 * zeta


def test_hammer_with_a_force_record(tmp_path: Path) -> None:
    """A 0.5 ms half-sine hit through a single-DOF system, ζ = 0.02, both records as CSV and
    response noise: ζ within 4 %; c = 2ζmω_p; damping.zeta gives the model that modal ζ."""
    rate = 20_000.0
    n = int(2 * rate)
    force = np.zeros(n)
    pulse = np.sin(np.pi * np.arange(int(5e-4 * rate)) / int(5e-4 * rate))
    force[2000 : 2000 + pulse.size] = 1000 * pulse
    resp = sdof_acceleration(force, 380.0, 0.02, rate) / 58.0
    resp += np.random.default_rng(3).normal(0, 1e-3 * np.max(np.abs(resp)), n)
    write_csv(tmp_path / "force.csv", force, rate)
    write_csv(tmp_path / "resp.csv", resp, rate)
    out = tmp_path / "cal"
    run_calibration(
        HammerInputs(
            measured=str(tmp_path / "resp.csv"),
            channel="a",
            excitation=str(tmp_path / "force.csv"),
            excitation_channel="a",
            band="200:600",
            out=str(out),
        )
    )
    result = json.loads((out / "calibration_hammer.json").read_text())
    fitted = result["fitted"]
    assert fitted["modal_zeta"] == pytest.approx(0.02, rel=0.04)
    peak = result["details"]["peak_hz"]
    assert fitted["damping_coefficient_n_s_per_m"] == pytest.approx(
        2 * fitted["modal_zeta"] * 58.0 * 2 * math.pi * peak, rel=1e-9
    )
    loaded = load_params(out / "params.yaml")
    assert loaded.damping.zeta == pytest.approx(fitted["damping.zeta"])
    assert calibrate.axial_mode(loaded).modal_damping == pytest.approx(
        fitted["modal_zeta"], rel=1e-6
    )
    assert "modal_zeta" in (out / "calibration_hammer.md").read_text()


def test_hammer_from_an_frf_table(tmp_path: Path) -> None:
    f = np.linspace(0, 1000, 4001)
    r = f / 400.0
    mag = r**2 / np.sqrt((1 - r**2) ** 2 + (2 * 0.04 * r) ** 2)
    np.savetxt(
        tmp_path / "frf.csv",
        np.column_stack([f, mag]),
        delimiter=",",
        header="frequency,magnitude",
        comments="",
    )
    out = tmp_path / "cal"
    run_calibration(HammerInputs(frf=str(tmp_path / "frf.csv"), band="250:600", out=str(out)))
    fitted = json.loads((out / "calibration_hammer.json").read_text())["fitted"]
    assert fitted["modal_zeta"] == pytest.approx(0.04, rel=0.01)


@pytest.mark.parametrize(
    "args, message",
    [
        ([], "give either --measured (an impulse response) or --frf"),
        (["--frf", "a.csv", "--measured", "b.csv"], "give either --measured"),
        # an empty --frf is a file name like any other (it was read as "no --frf" and the
        # missing --measured ended in a TypeError)
        (["--frf", ""], "no such file"),
    ],
    ids=["neither", "both", "empty-frf"],
)
def test_hammer_bad_input(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["hammer", *args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ballscrew-calibrate: error:") and message in err, err
    assert "Traceback" not in err


# -- slip -------------------------------------------------------------------------------------


def passage_log(
    params: ModelParams, feed_mm_min: float, slip: float, duration: float, seed: int
) -> np.ndarray:
    """Ball passages at slip × the model's rate, each ringing a 380 Hz resonance, noise at half
    the RMS."""
    rng = np.random.default_rng(seed)
    hz = slip * screw_prediction(params, feed_mm_min * 1e-3 / 60).ball_passage_hz
    n = int(duration * RATE)
    x = np.zeros(n)
    impacts = np.round(np.arange(0, duration, 1 / hz) * RATE).astype(int)
    x[impacts[impacts < n]] = 1.0
    x = sdof_acceleration(x, 380.0, 0.03, RATE)
    return x + rng.normal(0, 0.5 * np.std(x), n)


@pytest.mark.slow
def test_slip_from_three_feeds_merges_with_damping(
    tmp_path: Path, params: ModelParams, capsys: pytest.CaptureFixture[str]
) -> None:
    """True slip 0.97 at 3000/6000/9000 mm/min, 12 s each: slip within ±0.002 and its σ below
    0.002; the fitted value goes into the same params.yaml as an earlier damping fit."""
    out = tmp_path / "cal"
    out.mkdir()
    (out / "params.yaml").write_text("damping:\n  zeta: 0.04\n")
    argv = ["slip", "--channel", "a", "--out", str(out)]
    for k, feed in enumerate((3000.0, 6000.0, 9000.0)):
        path = write_csv(tmp_path / f"feed{k}.csv", passage_log(params, feed, 0.97, 12.0, k))
        argv += ["--measured", str(path), "--feed-mm-min", str(feed)]
    assert main(argv) == 0
    assert "contact.slip_factor = 0.97" in capsys.readouterr().out
    fitted = json.loads((out / "calibration_slip.json").read_text())["fitted"]
    assert fitted["contact.slip_factor"] == pytest.approx(0.97, abs=0.002)
    assert 0 < fitted["contact.slip_factor_sigma"] < 0.002
    loaded = load_params(out / "params.yaml")
    assert loaded.contact.slip_factor == pytest.approx(fitted["contact.slip_factor"])
    assert loaded.damping.zeta == 0.04


def test_slip_bad_input(
    tmp_path: Path, params: ModelParams, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_csv(tmp_path / "a.csv", passage_log(params, 6000.0, 1.0, 2.0, 0))
    assert (
        main(
            [
                "slip",
                "--measured",
                str(path),
                "--feed-mm-min",
                "6000",
                "--feed-mm-min",
                "9000",
                "--channel",
                "a",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    assert "1 --measured logs but 2 --feed-mm-min" in capsys.readouterr().err
    assert (
        main(
            [
                "slip",
                "--measured",
                str(path),
                "--feed-mm-min",
                "6000",
                "--channel",
                "a",
                "--resolution",
                "0.1",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    assert "too short for a resolution of 0.1 Hz" in capsys.readouterr().err


# -- resonance --------------------------------------------------------------------------------


@pytest.mark.slow
def test_resonance_exact_frequency_gives_back_the_preload(
    params: ModelParams, tmp_path: Path
) -> None:
    """The model's own frequency at F_p = 2500 N as the 'measurement': F_p within 0.1 %; the
    Young's modulus scale 1.2 likewise."""
    for name, value in (
        ("preload.axial_preload", 2500.0),
        ("material.youngs_modulus", 1.2 * 206e9),
    ):
        target = calibrate.axial_mode(params.replace({name: value})).frequency_hz
        out = tmp_path / name
        run_calibration(ResonanceInputs(measured_hz=target, parameter=name, out=str(out)))
        group, key = name.split(".")
        fitted = getattr(getattr(load_params(out / "params.yaml"), group), key)
        assert fitted == pytest.approx(value, rel=1e-3)


@pytest.mark.slow
def test_resonance_from_a_noisy_response(params: ModelParams, tmp_path: Path) -> None:
    """Random excitation of a ζ = 0.03 mode at the model's frequency for F_p = 2500 N, 40 s:
    the fitted preload is within 3 reported σ and within 10 % of 2500 N."""
    target = calibrate.axial_mode(params.replace({"preload.axial_preload": 2500.0})).frequency_hz
    rng = np.random.default_rng(7)
    n = int(40 * RATE)
    x = sdof_acceleration(rng.normal(0, 1, n), target, 0.03, RATE) + rng.normal(0, 0.05, n)
    out = tmp_path / "cal"
    run_calibration(
        ResonanceInputs(
            measured=str(write_csv(tmp_path / "r.csv", x)),
            channel="a",
            band="300:500",
            out=str(out),
        )
    )
    fitted = json.loads((out / "calibration_resonance.json").read_text())["fitted"]
    value, sigma = fitted["preload.axial_preload"], fitted["preload.axial_preload_sigma"]
    assert abs(value - 2500) < 3 * sigma
    assert value == pytest.approx(2500, rel=0.10)


def test_resonance_out_of_reach(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """480 Hz is above anything the preload can give (the shaft's axial spring is in series)."""
    assert main(["resonance", "--measured-hz", "480", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "no preload.axial_preload" in err and "reaches the target" in err
    assert not (tmp_path / "o" / "params.yaml").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        # "± nan" with exit 0, a negative σ taken as its size, a CommandError traceback
        (["resonance", "--measured-hz", "300", "--measured-sigma-hz", "nan"], "nan is not finite"),
        (["resonance", "--measured-hz", "300", "--measured-sigma-hz", "-5"], "= -5 Hz is out"),
        (["resonance", "--measured-hz", "300", "--force-z", "nan"], "--force-z: nan is not"),
        # NaN (invalid JSON) or a negative damping coefficient in calibration_hammer.json
        (["hammer", "--frf", "f.csv", "--mass", "nan"], "--mass: nan is not finite"),
        (["hammer", "--frf", "f.csv", "--mass", "-1"], "--mass = -1 kg is out of range"),
    ],
    ids=["sigma-nan", "sigma-negative", "force-nan", "mass-nan", "mass-negative"],
)
def test_a_sigma_load_or_mass_out_of_range_is_named(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = np.linspace(0, 1000, 4001)
    r = f / 400.0
    mag = r**2 / np.sqrt((1 - r**2) ** 2 + (2 * 0.04 * r) ** 2)
    table = np.column_stack([f, mag])
    np.savetxt(tmp_path / "f.csv", table, delimiter=",", header="frequency,magnitude", comments="")
    args = [str(tmp_path / a) if a == "f.csv" else a for a in args]
    out = tmp_path / "o"
    assert main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ballscrew-calibrate: error:") and message in err, err
    assert not out.exists()


# -- writing the parameter file (issue 14) ----------------------------------------------------


def test_write_params_into_a_file_under_ballscrew(tmp_path: Path) -> None:
    """The fitted preload goes under `ballscrew:` where load_params reads it (it was written at
    the top level and ignored: 2500 N written, 1690 N loaded); the document's rest stays."""
    path = tmp_path / "params.yaml"
    path.write_text("duration: 0.1\nballscrew:\n  damping:\n    zeta: 0.04\n")
    calibrate.write_params(path, {"preload": {"axial_preload": 2500.0}})
    loaded = load_params(path)
    assert loaded.preload.axial_preload == 2500.0 and loaded.damping.zeta == 0.04
    text = path.read_text()
    assert "duration: 0.1" in text and "\npreload:" not in text


@pytest.mark.slow
@pytest.mark.parametrize("nested", [False, True], ids=["top", "ballscrew"])
def test_calibrate_with_params_start_keeps_its_values(
    tmp_path: Path, params: ModelParams, nested: bool
) -> None:
    """--params START: params.yaml is START with the fitted value merged in, so it can replace
    START (its preload of 2000 N and its contact angle stay)."""
    start = tmp_path / "start.yaml"
    tree = "preload:\n  axial_preload: 2000.0\ngeometry:\n  contact_angle_deg: 40.0\n"
    start.write_text(
        "ballscrew:\n" + "".join(f"  {line}\n" for line in tree.splitlines()) if nested else tree
    )
    target = calibrate.axial_mode(load_params(start)).frequency_hz * 1.01
    out = tmp_path / "cal"
    run_calibration(
        ResonanceInputs(
            measured_hz=target, parameter="material.youngs_modulus", params=str(start), out=str(out)
        )
    )
    written = load_params(out / "params.yaml")
    assert written.preload.axial_preload == 2000.0
    assert written.geometry.contact_angle_deg == 40.0
    assert written.material.youngs_modulus > 206e9
    assert calibrate.axial_mode(written).frequency_hz == pytest.approx(target, rel=1e-3)


@pytest.mark.slow
def test_fitted_preload_force_replaces_a_start_interference(tmp_path: Path) -> None:
    """A resonance fit of the force into a START that gives the interference: one form only."""
    start = tmp_path / "start.yaml"
    start.write_text("preload:\n  interference: 3.0e-6\n")
    base = load_params(start)
    target = calibrate.axial_mode(base).frequency_hz * 1.01
    out = tmp_path / "cal"
    run_calibration(ResonanceInputs(measured_hz=target, params=str(start), out=str(out)))
    written = load_params(out / "params.yaml")
    assert written.preload.interference is None and written.preload.axial_preload > 0
