# SPDX-License-Identifier: Apache-2.0
"""A dataset on disk: ``runs/<case>.npz`` per case and ``manifest.csv`` with a row per case.

Each run file is a plain NumPy archive (``numpy.load`` reads it: a training pipeline needs no
ROS and no MCAP reader): ``t`` [s], ``acceleration`` (samples, 3) [m/s²] of the worktable (x, y,
z), ``sample_rate_hz`` and the labels as 0-d arrays (texts and numbers). The manifest is a CSV
(the standard library writes it; Parquet would need pyarrow, which the package does not depend
on and a table of a few thousand rows does not need): the labels and the features of the z
acceleration, in the grid order, each number written with 12 significant digits, so two runs
whose results agree write the same bytes.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from ballscrew_ros.analysis.metrics import AnalysisOptions
from ballscrew_ros.analysis.signals import (
    Spectrum,
    envelope_spectrum,
    remove_offset,
    waveform_stats,
)
from ballscrew_ros.study.dataset_run import LabelledRun
from ballscrew_ros.study.dataset_spec import Dataset, DatasetCase

#: the characteristic lines whose envelope amplitude is a feature (CharacteristicFrequencies
#: field → column stem)
LINES = {
    "nut_passage_hz": "nut_passage",
    "screw_passage_hz": "screw_passage",
    "twice_spin_hz": "twice_spin",
    "train_hz": "train",
    "screw_hz": "screw",
}
#: a line's amplitude is the envelope spectrum's largest bin within ± this fraction of its
#: frequency (ballscrew-compare's search window) ...
LINE_WINDOW = AnalysisOptions().passage_window
#: ... or within ± one bin, if wider: a low line (the ball train's) still has bins
LINE_WINDOW_BINS = 1.0
COLUMNS = (
    "case",
    "fault",
    "severity_key",
    "severity",
    "rpm",
    "feed_m_s",
    "load_N",
    "seed",
    "label",
    "file",
    "rms_m_s2",
    "kurtosis",
    "crest_factor",
    *(f"{stem}_hz" for stem in LINES.values()),
    *(f"envelope_{stem}_m_s2" for stem in LINES.values()),
)
#: significant digits of every number in the manifest
DIGITS = 12


@dataclass(frozen=True)
class Features:
    """What the manifest reports of a run's z acceleration (its mean removed)."""

    rms: float  # [m/s²]
    kurtosis: float  # Pearson's (3 for a Gaussian)
    crest_factor: float  # peak / RMS
    line_hz: dict[str, float]  # LINES key → the line [Hz]
    envelope: dict[str, float]  # LINES key → the envelope spectrum's amplitude there [m/s²]


def line_amplitude(spec: Spectrum, hz: float) -> float:
    """The largest bin within the line's window. Not the strongest local maximum, which
    ballscrew-compare reports and which a healthy record may lack: a feature has a value in
    every row (the floor where there is no line)."""
    half = max(LINE_WINDOW * hz, LINE_WINDOW_BINS * spec.resolution)
    return float(spec.amplitude[np.abs(spec.f - hz) <= half].max())


def features(run: LabelledRun, rate: float, resolution: float) -> Features:
    """RMS, kurtosis, crest factor and the envelope-spectrum amplitude at each line of
    :data:`LINES` of the z acceleration sampled at ``rate`` [Hz]."""
    z = remove_offset(run.acceleration[:, 2])
    stats = waveform_stats(z)
    env = envelope_spectrum(z, rate, resolution)
    lines = run.lines.as_dict()
    return Features(
        rms=stats.rms,
        kurtosis=stats.kurtosis,
        crest_factor=stats.crest_factor,
        line_hz={name: lines[name] for name in LINES},
        envelope={name: line_amplitude(env, lines[name]) for name in LINES},
    )


def run_file(case: DatasetCase) -> str:
    """The run's file, relative to the dataset folder."""
    return f"runs/{case.case}.npz"


def _number(x: float) -> str:
    return f"{x:.{DIGITS}g}"


def manifest_row(case: DatasetCase, f: Features) -> list[str]:
    return [
        case.case,
        case.fault,
        case.severity_key,
        _number(case.severity),
        _number(case.rpm),
        _number(case.speed.feed_velocity),
        _number(case.load),
        str(case.seed),
        case.label,
        run_file(case),
        _number(f.rms),
        _number(f.kurtosis),
        _number(f.crest_factor),
        *(_number(f.line_hz[name]) for name in LINES),
        *(_number(f.envelope[name]) for name in LINES),
    ]


def manifest_text(dataset: Dataset, runs: list[LabelledRun]) -> str:
    """The manifest of ``runs`` (one per case, in the dataset's case order)."""
    rate = 1.0 / dataset.output_period
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for case, run in zip(dataset.cases, runs, strict=True):
        writer.writerow(manifest_row(case, features(run, rate, dataset.envelope_resolution)))
    return out.getvalue()


def _replace(path: Path, write: Callable[[BinaryIO], object]) -> None:
    """Write through a temporary file and rename it, so that a killed write leaves no half
    file under the final name."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as file:
            write(file)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_run(path: Path, dataset: Dataset, case: DatasetCase, run: LabelledRun) -> None:
    """``runs/<case>.npz``: the samples and the labels (numpy only)."""
    arrays: dict[str, Any] = {  # (Any: savez's typing would take one for allow_pickle)
        "t": run.t,
        "acceleration": run.acceleration,
        "sample_rate_hz": np.asarray(1.0 / dataset.output_period),
        "case": np.asarray(case.case),
        "fault": np.asarray(case.fault),
        "severity_key": np.asarray(case.severity_key),
        "severity": np.asarray(case.severity),
        "rpm": np.asarray(case.rpm),
        "feed_m_s": np.asarray(case.speed.feed_velocity),
        "load_N": np.asarray(case.load),
        "seed": np.asarray(case.seed),
        "label": np.asarray(case.label),
    }
    _replace(path, lambda file: np.savez(file, **arrays))


def write_dataset(out: Path, dataset: Dataset, runs: list[LabelledRun]) -> list[Path]:
    """Every run's file and the manifest under ``out`` (the runs first: a manifest names only
    files that exist)."""
    (out / "runs").mkdir(parents=True, exist_ok=True)
    files = []
    for case, run in zip(dataset.cases, runs, strict=True):
        path = out / run_file(case)
        write_run(path, dataset, case, run)
        files.append(path)
    manifest = out / "manifest.csv"
    text = manifest_text(dataset, runs).encode()
    _replace(manifest, lambda file: file.write(text))
    return [manifest, *files]
