# SPDX-License-Identifier: Apache-2.0
"""The offline simulator's output folder: timeseries.csv / .npz, summary.json and z.png (what
``ballscrew-sim run --out DIR`` writes), and a run that writes it.

Units: SI in the files; µm and mm/min only in the figure's labels and the summary (simulate.py).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ballscrew_ros.params import ParameterError
from ballscrew_ros.simulate import RunResult, Scenario, run_scenario, summarize, timeseries_columns
from ballscrew_ros.solvers.backend import DEFAULT_BACKEND
from ballscrew_ros.units import feed_to_mm_min


@dataclass(frozen=True)
class SimRun:
    """A finished run: the result, its summary (with ``out`` when a folder was written)."""

    result: RunResult
    summary: dict[str, Any]


def check_out_folder(out: Path) -> None:
    """Nothing is overwritten: the folder must be new or empty."""
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {out}: exists and is not a folder; choose a new one")
    if out.exists() and any(out.iterdir()):
        raise ParameterError(
            f"--out {out}: folder exists and is not empty; "
            "choose a new one (nothing is overwritten)"
        )


def simulate_to_folder(
    scenario: Scenario,
    out: Path | None = None,
    backend: str = DEFAULT_BACKEND,
    progress: Callable[[float], None] | None = None,
) -> SimRun:
    """Run the scenario; with ``out``, write the output folder (checked before the run)."""
    if out is not None:
        check_out_folder(out)
    result = run_scenario(scenario, backend=backend, progress=progress)
    summary = summarize(result)
    if out is not None:
        write_outputs(result, summary, out)
        summary["out"] = str(out)
    return SimRun(result=result, summary=summary)


def write_outputs(result: RunResult, summary: dict[str, Any], out: Path) -> None:
    """timeseries.csv / .npz, summary.json and z.png (worktable z displacement and acceleration)."""
    out.mkdir(parents=True, exist_ok=True)
    cols = timeseries_columns(result.samples, result.scenario.params)
    np.savez_compressed(out / "timeseries.npz", allow_pickle=False, **cols)
    names = list(cols)
    np.savetxt(
        out / "timeseries.csv",
        np.column_stack([cols[n] for n in names]),
        delimiter=",",
        header=",".join(names),
        comments="",
        fmt="%.10g",
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    s = result.samples
    fig = Figure(figsize=(9, 6))  # no pyplot: no backend, no global figure state
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(s.t, s.q[:, 2] * 1e6, lw=0.8)
    ax1.set_ylabel("worktable z displacement [µm]")
    ax2.plot(s.t, (s.feed_acceleration + s.a[:, 2]), lw=0.6, color="tab:red")
    ax2.set_ylabel("worktable z acceleration [m/s²]")
    ax2.set_xlabel("time [s]")
    ax1.set_title(
        f"feed {feed_to_mm_min(result.scenario.feed_velocity):.0f} mm/min, "
        f"F0 = {result.scenario.load.force[2]:.0f} N, ξ = {result.scenario.position:g}; "
        f"ball passage {result.ball_passage_hz:.4g} Hz"
    )
    fig.tight_layout()
    fig.savefig(out / "z.png", dpi=110)
