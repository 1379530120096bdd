# SPDX-License-Identifier: Apache-2.0
"""A finished study on disk: CSV of every curve, PNG figures, a Markdown summary.

CSV columns are SI with the unit in the name (``amplitude_m``); figures and the summary show
µm and ms for reading (converted here, at the edge).
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from ballscrew_ros.study.runner import StudyRun
from ballscrew_ros.study.tasks import Result, SweepResult, SweepTask, Task, TimeHistoryResult

UM = 1e6  # m → µm
MS = 1e3  # s → ms
#: up and down sweeps "differ" where their amplitudes differ by more than this fraction
JUMP_THRESHOLD = 0.10
VARIABLE_LABEL = {"omega": "excitation ω [rad/s]", "amplitude": "load amplitude A [N]"}


@dataclass(frozen=True)
class Peak:
    value: float  # sweep value at the peak (ω [rad/s] or A [N])
    amplitude: float  # [m]


def peak(values: np.ndarray, amplitude: np.ndarray) -> Peak:
    """The largest amplitude, refined by a parabola through it and its two neighbours; left
    as sampled where a neighbour lies past a jump (below half the peak)."""
    order = np.argsort(values)
    x, y = np.asarray(values)[order], np.asarray(amplitude)[order]
    i = int(np.argmax(y))
    if 0 < i < x.size - 1 and min(y[i - 1], y[i + 1]) >= 0.5 * y[i]:
        c2, c1, c0 = np.polyfit(x[i - 1 : i + 2] - x[i], y[i - 1 : i + 2], 2)
        if c2 < 0:
            dx = -c1 / (2 * c2)
            return Peak(float(x[i] + dx), float(c0 + c1 * dx + c2 * dx * dx))
    return Peak(float(x[i]), float(y[i]))


def differing_range(
    up: SweepResult, down: SweepResult, threshold: float = JUMP_THRESHOLD
) -> tuple[float, float] | None:
    """The span of sweep values where the up and down sweeps' amplitudes differ by more than
    ``threshold`` (relative to the larger one): the hysteresis of a jump; None if nowhere."""
    x = np.asarray(up.value)
    order = np.argsort(down.value)
    a_down = np.interp(x, np.asarray(down.value)[order], np.asarray(down.amplitude)[order])
    a_up = np.asarray(up.amplitude)
    differ = np.abs(a_up - a_down) > threshold * np.maximum(a_up, a_down)
    if not differ.any():
        return None
    return float(x[differ].min()), float(x[differ].max())


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").lower() or "case"


def _write_csv(path: Path, header: list[str], rows: Iterable[Iterable[Any]]) -> Path:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def _pairs(run: StudyRun) -> list[tuple[Task, Result]]:
    return list(zip(run.tasks, run.results, strict=True))


def _sweep_pairs(run: StudyRun) -> list[tuple[SweepTask, SweepResult]]:
    """The tasks and results of a sweep study, typed (a study runs one kind of task)."""
    pairs = []
    for task, r in _pairs(run):
        if not isinstance(task, SweepTask) or not isinstance(r, SweepResult):
            raise TypeError(f"{task.case}: a {type(r).__name__} in a sweep study")
        pairs.append((task, r))
    return pairs


def _history_pairs(run: StudyRun) -> list[tuple[Task, TimeHistoryResult]]:
    """The tasks and results of a time-history study, typed."""
    pairs = []
    for task, r in _pairs(run):
        if not isinstance(r, TimeHistoryResult):
            raise TypeError(f"{task.case}: a {type(r).__name__} in a time-history study")
        pairs.append((task, r))
    return pairs


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_outputs(run: StudyRun, out_dir: Path) -> list[Path]:
    """Write the CSV files, figures and ``summary.md`` of a study; returns the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if run.study.kind == "sweep":
        files = _sweep_csv(run, out_dir) + _sweep_figures(run, out_dir)
    else:
        files = _history_csv(run, out_dir) + _history_figures(run, out_dir)
    summary = out_dir / "summary.md"
    summary.write_text(summary_markdown(run, [f.name for f in files]))
    return files + [summary]


# -- sweeps ---------------------------------------------------------------------------------
def _sweep_csv(run: StudyRun, out: Path) -> list[Path]:
    var = run.study.sweep.variable if run.study.sweep else "omega"
    curves, spectra, poincare = [], [], []
    for task, r in _sweep_pairs(run):
        for i, value in enumerate(r.value):
            curves.append(
                [
                    task.case,
                    task.direction,
                    var,
                    value,
                    r.omega[i],
                    r.amplitude[i],
                    r.mean[i],
                    bool(r.converged[i]),
                    int(r.periods[i]),
                ]
            )
            for order, amp in zip(r.orders, r.spectrum[i], strict=True):
                spectra.append(
                    [task.case, task.direction, value, r.omega[i], order, order * r.omega[i], amp]
                )
            for k, (z, v) in enumerate(zip(r.poincare_z[i], r.poincare_v[i], strict=True)):
                if math.isfinite(z):
                    poincare.append([task.case, task.direction, value, k, z, v])
    return [
        _write_csv(
            out / "curves.csv",
            [
                "case",
                "direction",
                "variable",
                "value",
                "omega_rad_s",
                "amplitude_m",
                "mean_m",
                "converged",
                "periods",
            ],
            curves,
        ),
        _write_csv(
            out / "spectra.csv",
            [
                "case",
                "direction",
                "value",
                "omega_rad_s",
                "order",
                "response_omega_rad_s",
                "amplitude_m",
            ],
            spectra,
        ),
        _write_csv(
            out / "poincare.csv", ["case", "direction", "value", "index", "z_m", "v_m_s"], poincare
        ),
    ]


def _case_colours(run: StudyRun) -> dict[str, Any]:
    cmap = plt.get_cmap("viridis" if len(run.study.cases) > 4 else "tab10")
    n = max(1, len(run.study.cases) - 1)
    return {
        c.label: cmap(i / n if len(run.study.cases) > 4 else i)
        for i, c in enumerate(run.study.cases)
    }


def _sweep_figures(run: StudyRun, out: Path) -> list[Path]:
    var = run.study.sweep.variable if run.study.sweep else "omega"
    colours = _case_colours(run)
    files = []
    fig, ax = plt.subplots(figsize=(8, 5))
    for task, r in _sweep_pairs(run):
        up = task.direction == "up"
        ax.plot(
            r.value,
            r.amplitude * UM,
            "-" if up else "--",
            marker="." if up else "x",
            ms=4,
            color=colours[task.case],
            label=f"{task.case} ({task.direction})",
        )
    ax.set_xlabel(VARIABLE_LABEL[var])
    ax.set_ylabel("amplitude of z_w, (max − min)/2 [µm]")
    ax.set_title(run.study.name)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    files.append(_save(fig, out / "amplitude_frequency.png"))

    fig, ax = plt.subplots(figsize=(8, 5))
    for task, r in _sweep_pairs(run):
        x = np.repeat(r.value[:, None], r.poincare_z.shape[1], axis=1)
        up = task.direction == "up"
        ax.plot(
            x.ravel(),
            r.poincare_z.ravel() * UM,
            "." if up else "x",
            ms=3 if up else 5,
            alpha=1.0 if up else 0.6,
            color=colours[task.case],
            label=f"{task.case} ({task.direction})",
        )
    ax.set_xlabel(VARIABLE_LABEL[var])
    ax.set_ylabel("Poincaré section z_w (once per period) [µm]")
    ax.set_title(f"{run.study.name}: bifurcation diagram")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, markerscale=2)
    files.append(_save(fig, out / "bifurcation.png"))

    first_direction = run.study.sweep.directions[0] if run.study.sweep else "up"
    for task, r in _sweep_pairs(run):
        if var != "omega" or task.direction != first_direction:
            continue
        fig = plt.figure(figsize=(8, 6))
        ax3 = fig.add_subplot(projection="3d")
        ac = r.orders > 0  # the mean (order 0) is in curves.csv
        for i in range(r.value.size):
            omega = r.omega[i]
            ax3.plot(
                r.orders[ac] * omega,
                np.full(int(ac.sum()), omega),
                r.spectrum[i][ac] * UM,
                lw=0.8,
                color=colours[task.case],
            )
        ax3.set_xlabel("response ω [rad/s]")
        ax3.set_ylabel("excitation ω [rad/s]")
        ax3.set_zlabel("amplitude [µm]")
        ax3.set_title(f"{run.study.name}: spectrum waterfall, {task.case} ({task.direction})")
        files.append(_save(fig, out / f"waterfall_{_slug(task.case)}.png"))
    return files


# -- time histories -------------------------------------------------------------------------
def _history_csv(run: StudyRun, out: Path) -> list[Path]:
    hist: list[list[Any]] = []
    spec: list[list[Any]] = []
    poin: list[list[Any]] = []
    for task, r in _history_pairs(run):
        for i in range(r.t.size):
            hist.append(
                [
                    task.case,
                    r.t[i],
                    r.q[i, 2],
                    r.v_z[i],
                    r.a_z[i],
                    r.external_force_z[i],
                    r.axial_load[i, 0],
                    r.axial_load[i, 1],
                    int(r.loaded_balls[i, 0]),
                    int(r.loaded_balls[i, 1]),
                ]
            )
        spec.extend([task.case, w, a] for w, a in zip(r.spectrum_omega, r.spectrum, strict=True))
        if r.poincare_z is not None and r.poincare_v is not None:
            poin.extend(
                [task.case, k, z, v]
                for k, (z, v) in enumerate(zip(r.poincare_z, r.poincare_v, strict=True))
            )
    files = [
        _write_csv(
            out / "time_history.csv",
            [
                "case",
                "t_s",
                "z_w_m",
                "v_z_m_s",
                "a_z_m_s2",
                "force_z_N",
                "axial_load_left_N",
                "axial_load_right_N",
                "loaded_balls_left",
                "loaded_balls_right",
            ],
            hist,
        ),
        _write_csv(out / "spectrum.csv", ["case", "omega_rad_s", "amplitude_m"], spec),
    ]
    if poin:
        files.append(_write_csv(out / "poincare.csv", ["case", "index", "z_m", "v_m_s"], poin))
    return files


def _history_figures(run: StudyRun, out: Path) -> list[Path]:
    colours = _case_colours(run)
    pairs = _history_pairs(run)
    files = []
    # one panel per case: the ball-passage fluctuations are nanometres on micrometres
    fig, axes = plt.subplots(
        len(pairs), 1, figsize=(8, 1.2 + 2.2 * len(pairs)), sharex=True, squeeze=False
    )
    for ax, (task, r) in zip(axes[:, 0], pairs, strict=True):
        ax.plot(r.t * MS, r.q[:, 2] * UM, lw=0.8, color=colours[task.case])
        ax.set_ylabel("z_w [µm]")
        ax.set_title(task.case, fontsize=9)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [ms]")
    fig.suptitle(f"{run.study.name}: worktable axial displacement")
    files.append(_save(fig, out / "time_history.png"))

    fig, ax = plt.subplots(figsize=(6, 5))
    for task, r in pairs:
        ax.plot(r.q[:, 2] * UM, r.v_z * MS, lw=0.6, color=colours[task.case], label=task.case)
        if r.poincare_z is not None and r.poincare_v is not None:
            ax.plot(
                r.poincare_z * UM,
                r.poincare_v * MS,
                "o",
                ms=3,
                mfc="none",
                color=colours[task.case],
            )
    ax.set_xlabel("z_w [µm]")
    ax.set_ylabel("ż_w [mm/s]")
    ax.set_title("phase portrait (circles: Poincaré section)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    files.append(_save(fig, out / "phase_portrait.png"))

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for task, r in pairs:
        keep = r.spectrum_omega > 0
        ax.semilogy(
            r.spectrum_omega[keep],
            np.maximum(r.spectrum[keep] * UM, 1e-9),
            lw=0.8,
            color=colours[task.case],
            label=task.case,
        )
    ax.set_xlabel("ω [rad/s]")
    ax.set_ylabel("amplitude of z_w [µm] (Hann window)")
    ax.set_title("response spectrum")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    files.append(_save(fig, out / "spectrum.png"))
    bifurcation = _parameter_bifurcation(run)
    if bifurcation is not None:
        files.append(_save(bifurcation, out / "bifurcation.png"))
    return files


def _parameter_bifurcation(run: StudyRun) -> Any:
    """Poincaré points of z_w against the varied parameter (harmonic loads, numeric values),
    or None when the study has no such parameter."""
    values = {c.label: c.value for c in run.study.cases}
    pairs = [
        (values[t.case], r.poincare_z) for t, r in _history_pairs(run) if r.poincare_z is not None
    ]
    if (
        not run.study.vary_key
        or not pairs
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v, _ in pairs)
    ):
        return None
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for value, z in pairs:
        ax.plot(np.full(z.size, value), z * UM, "k.", ms=3)
    ax.set_xlabel(run.study.vary_key)
    ax.set_ylabel("Poincaré section z_w (once per load period) [µm]")
    ax.set_title(f"{run.study.name}: bifurcation diagram")
    ax.grid(alpha=0.3)
    return fig


# -- summary --------------------------------------------------------------------------------
def _fmt(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}g}"


def summary_markdown(run: StudyRun, files: list[str]) -> str:
    """The study in a page: what ran, the main numbers of every case, the files written."""
    s = run.study
    lines = [f"# Study: {s.name}", ""]
    if s.description:
        lines += [s.description, ""]
    st = run.stats
    backends = ", ".join(sorted({str(r.backend) for r in run.results}))
    steps = ", ".join(sorted({_fmt(c.params.integrator.dt) for c in s.cases}))
    lines += [
        f"- kind: {s.kind}; cases: {len(s.cases)}; tasks: {st.total} "
        f"({st.computed} computed, {st.cached} from the cache) in {st.seconds:.1f} s",
        f"- backend: {backends}; integrator dt: {steps} s",
        "",
    ]
    lines += [
        "## Cases (linearised at the static state)",
        "",
        "| case | ξ | F_z [N] | A_z [N] | ω_n axial [rad/s] | modal damping ratio | ζ |",
        "|---|---|---|---|---|---|---|",
    ]
    first: dict[str, Result] = {}
    for task, r in _pairs(run):
        first.setdefault(task.case, r)
    for c in s.cases:
        r = first[c.label]
        lines.append(
            f"| {c.label} | {c.axis.position:g} | {c.load.force[2]:g} | "
            f"{c.load.amplitude[2]:g} | {_fmt(r.linear_omega)} | "
            f"{_fmt(r.modal_damping, 3)} | {c.params.damping.zeta:g} |"
        )
    lines.append("")
    lines += _sweep_summary(run) if s.kind == "sweep" else _history_summary(run)
    lines += ["## Files", ""] + [f"- `{f}`" for f in files] + [""]
    return "\n".join(lines)


def _sweep_summary(run: StudyRun) -> list[str]:
    var = run.study.sweep.variable if run.study.sweep else "omega"
    unit = "rad/s" if var == "omega" else "N"
    lines = [
        "## Sweeps",
        "",
        f"| case | direction | points | converged | peak at [{unit}] | peak amplitude [µm] |",
        "|---|---|---|---|---|---|",
    ]
    by_case: dict[str, dict[str, SweepResult]] = {}
    for task, r in _sweep_pairs(run):
        by_case.setdefault(task.case, {})[task.direction] = r
        p = peak(r.value, r.amplitude)
        lines.append(
            f"| {task.case} | {task.direction} | {r.value.size} | "
            f"{int(np.sum(r.converged))} | {p.value:.1f} | {p.amplitude * UM:.3f} |"
        )
    both = {case: d for case, d in by_case.items() if "up" in d and "down" in d}
    if both:
        lines += [
            "",
            f"Up and down sweeps differing by more than {JUMP_THRESHOLD:.0%} "
            "(jumps with hysteresis):",
            "",
        ]
    for case, d in both.items():
        span = differing_range(d["up"], d["down"])
        text = "none" if span is None else f"{span[0]:.1f}–{span[1]:.1f} {unit}"
        lines.append(f"- {case}: {text}")
    return lines + [""]


def _history_summary(run: StudyRun) -> list[str]:
    lines = [
        "## Time histories",
        "",
        "| case | mean z_w [µm] | max − min [µm] | ball passage [Hz] | "
        "largest spectral peak [rad/s] | H3/H1 of the load frequency |",
        "|---|---|---|---|---|---|",
    ]
    for task, r in _history_pairs(run):
        z = r.q[:, 2]
        keep = r.spectrum_omega > 0
        w_peak = (
            r.spectrum_omega[keep][int(np.argmax(r.spectrum[keep]))] if keep.any() else float("nan")
        )
        h = r.harmonics
        ratio = f"{h[2] / h[0]:.2e}" if h is not None and h[0] > 0 else "–"
        lines.append(
            f"| {task.case} | {z.mean() * UM:.4f} | {(z.max() - z.min()) * UM:.4f} | "
            f"{r.ball_passage_hz:.4f} | {w_peak:.1f} | {ratio} |"
        )
    return lines + [""]
