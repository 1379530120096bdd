# SPDX-License-Identifier: Apache-2.0
"""ballscrew-compare lists the screw's characteristic lines (model/frequencies.py) as
predictions next to the envelope lines measured near them, at --feed-mm-min or at --rpm; the
ball-passage match stays as it was."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from ballscrew_ros.analysis.compare_run import CompareInputs, run_compare, summary_lines
from ballscrew_ros.analysis.metrics import compare_entry
from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.frequencies import LABELS, characteristic_frequencies
from ballscrew_ros.params import load_params
from ballscrew_ros.units import feed_from_rpm

RATE = 20_000.0  # Hz
RPM = 600.0


def impact_log(path: Path, hz: float, seconds: float = 2.0, seed: int = 0) -> Path:
    """Impacts at ``hz``, each ringing a 2 kHz resonance (ζ 0.05), plus noise at 30 % RMS: what
    a defect met once per period gives."""
    n = int(seconds * RATE)
    t = np.arange(n) / RATE
    impulses = np.zeros(n)
    impulses[np.round(np.arange(0.0, seconds, 1.0 / hz) * RATE).astype(int)] = 1.0
    ring = t[: int(0.01 * RATE)]
    kernel = np.exp(-0.05 * 2 * np.pi * 2000 * ring) * np.sin(2 * np.pi * 2000 * ring)
    x = scipy.signal.fftconvolve(impulses, kernel)[:n]
    x += np.random.default_rng(seed).normal(0, 0.3 * np.std(x), n)
    np.savetxt(
        path, np.column_stack([t, x]), delimiter=",", header="time,acc", comments="", fmt="%.10g"
    )
    return path


@pytest.fixture(scope="module")
def lines():
    params = load_params()
    return characteristic_frequencies(build_model(params), feed_from_rpm(RPM, params.geometry.lead))


@pytest.mark.slow  # a compare run end to end (~3 s each)
def test_a_screw_point_line_is_found_where_predicted(lines, tmp_path):
    """Impacts at the screw-point passage rate, the feed given in mm/min: the block lists every
    line with its label; the screw-point line's envelope match is within 0.5 %; the passage
    match of the channel is the nut-point line's, as before."""
    log = impact_log(tmp_path / "log.csv", lines.screw_passage_hz)
    feed_mm_min = RPM * 16.0  # 600 rpm on the 16 mm lead
    out = tmp_path / "report"
    result = run_compare(
        CompareInputs(measured=str(log), channel="acc", feed_mm_min=feed_mm_min, out=str(out))
    )
    m = compare_entry(result)
    block = m["characteristic_lines"]
    assert block["screw_rpm"] == pytest.approx(RPM, rel=1e-12)
    by_name = {line["name"]: line for line in block["lines"]}
    assert set(by_name) == set(LABELS)
    for name, hz in lines.as_dict().items():
        assert by_name[name]["predicted_hz"] == pytest.approx(hz, rel=1e-12)
    found = by_name["screw_passage_hz"]["envelope"]["measured"]
    assert abs(found["error_percent"]) < 0.5
    assert m["prediction"]["ball_passage_hz"] == pytest.approx(lines.nut_passage_hz, rel=1e-12)
    assert m["channels"]["measured"]["ball_passage"]["predicted_hz"] == pytest.approx(
        lines.nut_passage_hz, rel=1e-12
    )
    assert json.loads((out / "metrics.json").read_text())["characteristic_lines"] == block
    text = (out / "report.md").read_text()
    assert "Characteristic lines of the screw (predicted)" in text
    assert "ball passage over a screw point" in text
    page = (out / "report.html").read_text()
    assert "<h2>Characteristic lines of the screw (predicted)</h2>" in page
    assert page.count("<table>") == 2  # the channels' and the lines'
    assert any(line.startswith("predicted lines (model):") for line in summary_lines(result))


@pytest.mark.slow  # a compare run end to end (~3 s each)
def test_rpm_alone_gives_the_lines_but_no_passage_match(lines, tmp_path):
    """--rpm without a feed: the characteristic lines at that speed; the passage prediction and
    match stay off, as they were without a feed."""
    log = impact_log(tmp_path / "log.csv", lines.nut_passage_hz, seconds=1.0)
    m = compare_entry(
        run_compare(
            CompareInputs(measured=str(log), channel="acc", rpm=RPM, out=str(tmp_path / "r"))
        )
    )
    assert m["prediction"] is None and m["channels"]["measured"]["ball_passage"] is None
    nut = next(
        line for line in m["characteristic_lines"]["lines"] if line["name"] == "nut_passage_hz"
    )
    assert nut["predicted_hz"] == pytest.approx(lines.nut_passage_hz, rel=1e-12)
    assert abs(nut["envelope"]["measured"]["error_percent"]) < 1.0


@pytest.mark.slow  # a compare run end to end (~3 s each)
def test_a_bearing_gets_no_screw_lines(tmp_path):
    log = impact_log(tmp_path / "log.csv", 118.875, seconds=0.25)
    m = compare_entry(
        run_compare(
            CompareInputs(
                measured=str(log),
                channel="acc",
                out=str(tmp_path / "r"),
                resolution=5.0,
                bearing="balls=8,ball_mm=5.969,pitch_mm=31.623,angle_deg=0,shaft_hz=25",
            )
        )
    )
    assert m["characteristic_lines"] is None
