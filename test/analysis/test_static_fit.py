# SPDX-License-Identifier: Apache-2.0
"""The static stiffness calibration (issue 13): load–deflection rows made by the model itself
with a known stiffness scale (0.85) and interference give both back; unidentifiable rows and
bad input say so; the written parameters load in the simulator."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.analysis import static_fit
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.cli import calibrate as calibrate_cli
from ballscrew_ros.cli import sim as sim_cli
from ballscrew_ros.model.build import build_model
from ballscrew_ros.params import load_params

SCALE, INTERFERENCE = 0.85, 3.5e-6
#: a test at three preload settings, 21 loads from −20 to +20 kN each
FORCES = np.tile(np.linspace(-20e3, 20e3, 21), 3)
FACTORS = np.repeat([0.5, 1.0, 2.0], 21)


@pytest.fixture(scope="module")
def truth():
    return load_params(
        overrides={"contact.stiffness_scale": SCALE, "preload.interference": INTERFERENCE}
    )


def write_csv(path: Path, test: static_fit.LoadTest, groups: list[str] | None = None) -> Path:
    lines = ["force_n,z_um,preload_factor" + (",group" if groups else "")]
    for r in range(test.rows):
        lines.append(
            f"{test.force[r]:.6f},{test.z[r] * 1e6:.9f},{test.preload_factor[r]:g}"
            + (f",{groups[r]}" if groups else "")
        )
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.slow
def test_exact_rows_give_back_scale_and_interference(truth):
    """Noise-free rows from a start at the nominal parameters: both to 1e-6."""
    test = static_fit.synthetic_test(truth, FORCES[:21])
    fit = static_fit.fit_static(load_params(), test)
    assert fit.stiffness_scale.value == pytest.approx(SCALE, rel=1e-6)
    assert fit.preload.value == pytest.approx(INTERFERENCE, rel=1e-6)
    assert fit.interference_m == fit.preload.value
    assert fit.axial_preload_n == pytest.approx(build_model(truth).preload_force, rel=1e-6)
    assert fit.rms_um < 1e-6
    assert fit.stiffness_scale.start == 1.0


@pytest.mark.slow
def test_noise_005_um_within_1_percent(truth):
    """0.05 µm gauge noise: both within 1 % and within 3 reported σ."""
    test = static_fit.synthetic_test(truth, FORCES, preload_factor=FACTORS, noise_um=0.05)
    fit = static_fit.fit_static(load_params(), test)
    for value, sigma, true in (
        (fit.stiffness_scale.value, fit.stiffness_scale.sigma, SCALE),
        (fit.preload.value, fit.preload.sigma, INTERFERENCE),
    ):
        assert value == pytest.approx(true, rel=0.01)
        assert 0 < sigma < 0.01 * true and abs(value - true) < 3 * sigma
    assert 0.03 < fit.rms_um < 0.07  # the noise, not a misfit
    assert len(fit.rows) == FORCES.size
    diff = np.array([r.measured_um - r.fitted_um for r in fit.rows])
    np.testing.assert_allclose(diff, [r.difference_um for r in fit.rows])


@pytest.mark.slow
def test_relative_with_noise_through_the_cli(truth, tmp_path, capsys):
    """Only differences measured (a 7.3 µm gauge zero) and 0.05 µm noise, `--relative`: both
    within 1 %; the offset is found; params.yaml, the PNG, JSON and residual rows written; the
    simulator takes the params and gives the fitted z of a row."""
    test = static_fit.synthetic_test(
        truth,
        FORCES,
        preload_factor=FACTORS,
        noise_um=0.05,
        seed=3,
        offsets_um=np.full(FORCES.size, 7.3),
    )
    csv = write_csv(tmp_path / "test.csv", test)
    out = tmp_path / "cal"
    assert (
        calibrate_cli.main(["static", "--measured", str(csv), "--relative", "--out", str(out)]) == 0
    )
    printed = capsys.readouterr().out
    assert "contact.stiffness_scale = 0.8" in printed and "measured_um" in printed
    # the form that follows from the fit and the gauge zero are said too
    assert "preload.axial_preload = " in printed and " N follows" in printed
    assert "zero offset of group 'all' = 7." in printed and "warning" not in printed
    assert len([ln for ln in printed.splitlines() if ln.strip()[:2].strip().isdigit()]) >= 63
    result = json.loads((out / "calibration_static.json").read_text())
    fitted = result["fitted"]
    assert fitted["contact.stiffness_scale"] == pytest.approx(SCALE, rel=0.01)
    assert fitted["preload.interference"] == pytest.approx(INTERFERENCE, rel=0.01)
    assert result["details"]["offsets_um"]["all"]["offset"] == pytest.approx(7.3, abs=0.1)
    assert (out / "static_fit.png").stat().st_size > 10_000
    params = load_params(out / "params.yaml")
    assert params.contact.stiffness_scale == pytest.approx(fitted["contact.stiffness_scale"])
    assert params.preload.interference == pytest.approx(fitted["preload.interference"])
    assert params.preload.axial_preload is None
    first_full = result["details"]["rows"][21 + 15]  # rows 22–42: preload factor 1
    assert first_full["preload_factor"] == 1.0
    assert (
        sim_cli.main(
            [
                "static",
                "--params",
                str(out / "params.yaml"),
                "--force-z",
                str(first_full["force_n"]),
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    offset = result["details"]["offsets_um"]["all"]["offset"]
    assert summary["z_um"] == pytest.approx(first_full["fitted_um"] - offset, abs=1e-6)
    assert summary["preload"]["given"] == "interference"


@pytest.mark.slow
def test_preload_as_force_and_groups(truth, tmp_path):
    """`--preload-as force` fits F_p (the truth's 0.85·K δ0^{3/2} share); two groups with their
    own zero offsets."""
    test = static_fit.synthetic_test(truth, FORCES[:21])
    groups = ["a" if r % 2 == 0 else "b" for r in range(21)]
    shifted = static_fit.LoadTest(
        test.force,
        test.z + np.where(np.arange(21) % 2, -5e-6, 2e-6),
        test.position,
        test.preload_factor,
        test.group,
        (),
        "",
    )
    csv = write_csv(tmp_path / "g.csv", shifted, groups)
    fit = static_fit.fit_static(load_params(), static_fit.read_load_test(csv), "force")
    assert fit.preload_as == "force"
    assert fit.preload.value == pytest.approx(build_model(truth).preload_force, rel=1e-5)
    assert fit.interference_m == pytest.approx(INTERFERENCE, rel=1e-5)
    assert fit.offsets_um["a"][0] == pytest.approx(2.0, abs=1e-4)
    assert fit.offsets_um["b"][0] == pytest.approx(-5.0, abs=1e-4)
    assert fit.params_tree() == {
        "contact": {"stiffness_scale": fit.stiffness_scale.value},
        "preload": {"axial_preload": fit.preload.value},
    }


@pytest.mark.slow
def test_a_poorly_separated_fit_is_given_with_a_warning(truth, tmp_path, capsys):
    """Loads of 0.5–3 kN at one preload with 0.05 µm noise: scale and preload correlate beyond
    0.999 (−0.99989, below the refusal at 0.9999; the scale ± 33 %): the values come with a
    warning saying why."""
    test = static_fit.synthetic_test(truth, np.linspace(500.0, 3000.0, 11), noise_um=0.05, seed=1)
    fit = static_fit.fit_static(load_params(), test)
    assert static_fit.WEAK_CORRELATION < abs(fit.correlation) < static_fit.MAX_CORRELATION
    assert any(
        n.startswith("warning: contact.stiffness_scale and the preload are poorly separated")
        for n in fit.notes()
    )
    out = tmp_path / "cal"
    assert (
        calibrate_cli.main(
            ["static", "--measured", str(write_csv(tmp_path / "t.csv", test)), "--out", str(out)]
        )
        == 0
    )
    assert "warning: contact.stiffness_scale and the preload" in capsys.readouterr().out
    assert "poorly separated" in (out / "calibration_static.md").read_text()


@pytest.mark.parametrize(
    "forces, words",
    [
        ([3000.0], "from 1 row(s)"),
        ([3000.0] * 6, "determine only 1 combination"),
        ([0.0] * 4, "do not depend"),
    ],
    ids=["one_row", "one_load", "no_load"],
)
def test_unidentifiable_fits_say_so(truth, forces, words, tmp_path, capsys):
    test = static_fit.synthetic_test(truth, np.array(forces))
    with pytest.raises(AnalysisError, match="cannot identify") as err:
        static_fit.fit_static(load_params(), test)
    assert words in str(err.value)
    out = tmp_path / "cal"
    assert (
        calibrate_cli.main(
            ["static", "--measured", str(write_csv(tmp_path / "t.csv", test)), "--out", str(out)]
        )
        == 2
    )
    assert "cannot identify" in capsys.readouterr().err
    assert not (out / "params.yaml").exists()


@pytest.mark.slow
def test_one_load_at_several_preloads_is_identified(truth):
    """The same load at three preload settings: the preload change separates the two."""
    test = static_fit.synthetic_test(
        truth, np.full(6, 8000.0), preload_factor=np.array([0.5, 0.8, 1.0, 1.4, 2.0, 3.0])
    )
    fit = static_fit.fit_static(load_params(), test)
    assert fit.stiffness_scale.value == pytest.approx(SCALE, rel=1e-4)


@pytest.mark.parametrize(
    "text, words",
    [
        ("force_n,deflection\n1000,1\n", ["missing column 'z_um'"]),
        ("force_n,z_um\n1000,nan\n2000,2\n", ["data row 1", "'z_um'", "not finite"]),
        ("force_n,z_um\n1000,x\n", ["data row 1", "'x' is not a number"]),
        (
            "force_n,z_um\n-500000,-900\n1000,2\n2000,4\n4000,8\n",
            ["data row 1", "-500000 N", "beyond the model's range"],
        ),
        (
            "force_n,z_um,preload_factor\n1000,2,0\n",
            ["data row 1", "preload_factor = 0", "must be > 0"],
        ),
        ("force_n,z_um,position\n1000,2,1.5\n", ["position", "1.5", "out of range"]),
        # an IndexError traceback: the column named twice took two cells a row
        ("force_n,z_um,Force_N\n1000,2,1\n2000,4,1\n", ["two columns 'force_n'", "0 and 2"]),
        ("", ["empty file"]),
    ],
)
def test_bad_input_exit_2(tmp_path, capsys, text, words):
    csv = tmp_path / "bad.csv"
    csv.write_text(text)
    out = tmp_path / "cal"
    assert calibrate_cli.main(["static", "--measured", str(csv), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ballscrew-calibrate: error: ") and "Traceback" not in err
    for w in words:
        assert w in err
    assert not (out / "params.yaml").exists()
    assert (
        calibrate_cli.main(["static", "--measured", str(tmp_path / "none.csv"), "--out", str(out)])
        == 2
    )
    assert "cannot read" in capsys.readouterr().err


def test_ball_load_beyond_the_static_rating_is_out_of_range(truth):
    """A force whose balls pass the Hertz pressure of the static load rating (4.2 GPa)."""
    model = build_model(load_params())
    assert 3e3 < model.max_ball_load < 6e3
    test = static_fit.synthetic_test(load_params(), np.array([1e3, 2e3, 3e3, 4e3]))
    big = static_fit.LoadTest(
        np.array([1e3, 2e3, 3e3, -1.6e5]),
        test.z,
        test.position,
        test.preload_factor,
        test.group,
        (),
        "t.csv",
    )
    with pytest.raises(AnalysisError, match="data row 4.*beyond the model's range"):
        static_fit.fit_static(load_params(), big)


@pytest.mark.parametrize(
    "name, sep", [("t.csv", ","), ("t.csv", ";"), ("t.tsv", "\t"), ("t.txt", "\t")]
)
def test_load_test_reads_as_every_table(tmp_path, name, sep):
    """The comment lines and the delimiter of loaders.read_table; the text column kept."""
    path = tmp_path / name
    path.write_text(
        f"# gauge 1\n\nforce_n{sep}z_um{sep}group\n1000{sep}2.5{sep}a\n"
        f"# a comment between rows\n-1000{sep}-2.5{sep}b\n"
    )
    test = static_fit.read_load_test(path)
    assert test.force.tolist() == [1000.0, -1000.0]
    assert test.z.tolist() == pytest.approx([2.5e-6, -2.5e-6])
    assert test.group_names == ("a", "b") and test.group.tolist() == [0, 1]


def test_load_test_with_a_byte_order_mark(tmp_path):
    """A spreadsheet's "CSV UTF-8" export: force_n was reported missing (found '\ufeffforce_n')."""
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbfforce_n,z_um\n1000,2.5\n-1000,-2.5\n")
    test = static_fit.read_load_test(path)
    assert test.force.tolist() == [1000.0, -1000.0]
    assert test.z.tolist() == pytest.approx([2.5e-6, -2.5e-6])
