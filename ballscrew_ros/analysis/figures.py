# SPDX-License-Identifier: Apache-2.0
"""The figures of the comparison and of the twin: PNGs drawn with matplotlib (Agg backend) from
the analyses' results, which they only read."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import scipy.signal

from ballscrew_ros.analysis.metrics import ChannelAnalysis, Comparison, Prediction
from ballscrew_ros.analysis.orders import OrderAnalysis
from ballscrew_ros.analysis.twin import TwinResult
from ballscrew_ros.units import MM_PER_MIN, feed_to_mm_min

#: figure files, in the order the report shows them
FIGURES = {
    "time": "time_overlay.png",
    "spectra": "spectra_overlay.png",
    "envelope": "envelope_spectrum.png",
    "spectrogram": "spectrogram.png",
}
ORDER_FIGURE = "order_spectrum.png"
COLOURS = {"measured": "tab:blue", "sim": "tab:orange", "simulated": "tab:orange"}
DPI = 110
SPECTROGRAM_SLICES = 32
SPECTROGRAM_RANGE_DB = 60.0


def _save(fig: Any, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _label(ch: ChannelAnalysis) -> str:
    return f"{ch.role}: {ch.source} [{ch.name}]"


#: points of a time trace beyond which it is drawn as its min/max per bin: a 10-inch figure
#: at the report's dpi is about a thousand pixels wide, so the picture is the same, and a
#: trace of millions of samples no longer costs matplotlib gigabytes of path data
MAX_TRACE_POINTS = 20_000


def _trace(rate: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(t, x) of a trace to draw: the samples, or for a long one the min and max of each of
    MAX_TRACE_POINTS / 2 bins at the bin's start time (what the pixel column shows)."""
    if x.size <= MAX_TRACE_POINTS:
        return np.arange(x.size) / rate, x
    per = -(-x.size // (MAX_TRACE_POINTS // 2))
    bins = x.size // per
    body = x[: bins * per].reshape(bins, per)
    t = np.repeat(np.arange(bins) * per / rate, 2)
    return t, np.column_stack([body.min(axis=1), body.max(axis=1)]).ravel()


def time_overlay(
    path: Path, channels: list[ChannelAnalysis], comparison: Comparison | None
) -> None:
    """Both records over their aligned overlap (the simulated one shifted by the lag)."""
    fig, ax = plt.subplots(figsize=(10, 4))
    if comparison is not None and len(channels) == 2:
        al = comparison.alignment
        rate = channels[0].rate
        ax.plot(
            *_trace(rate, al.reference),
            lw=0.6,
            color=COLOURS["measured"],
            label=_label(channels[0]),
        )
        ax.plot(
            *_trace(rate, al.other),
            lw=0.6,
            color=COLOURS["sim"],
            alpha=0.8,
            label=f"{_label(channels[1])}, shifted {al.lag * 1e3:+.2f} ms",
        )
        ax.set_title(
            f"Time overlay after alignment (NRMSE {comparison.nrmse:.3g}, "
            f"r = {comparison.correlation:.3f})"
        )
    else:
        for ch in channels:
            ax.plot(*_trace(ch.rate, ch.x), lw=0.6, color=COLOURS[ch.role], label=_label(ch))
        ax.set_title("Time history")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("acceleration [m/s²]")
    ax.legend(loc="upper right", fontsize=8)
    _save(fig, path)


def spectra_overlay(path: Path, channels: list[ChannelAnalysis]) -> None:
    """Welch amplitude spectra on a log scale, with the top peaks marked."""
    fig, ax = plt.subplots(figsize=(10, 4))
    for ch in channels:
        ax.semilogy(
            ch.welch.f, ch.welch.amplitude, lw=0.7, color=COLOURS[ch.role], label=_label(ch)
        )
        ax.plot(
            [p.hz for p in ch.welch_peaks[:5]],
            [p.amplitude for p in ch.welch_peaks[:5]],
            "v",
            ms=5,
            color=COLOURS[ch.role],
        )
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("amplitude [m/s²]")
    ax.set_title(f"Welch spectra ({channels[0].welch.resolution:.3g} Hz bins)")
    ax.legend(loc="upper right", fontsize=8)
    _save(fig, path)


def _found_line(ax: Any, x: float, amplitude: float, role: str, label: str) -> None:
    """The line a channel's spectrum shows, ringed in its colour."""
    ax.plot(x, amplitude, "o", mfc="none", ms=9, color=COLOURS[role], label=label)


def _predicted_lines(ax: Any, x0: float, harmonics: int, label: str) -> None:
    """The predicted line ``x0`` and its harmonics, dashed, labelled once."""
    for k in range(1, harmonics + 1):
        ax.axvline(k * x0, color="tab:red", ls="--", lw=0.8, label=label if k == 1 else None)


def envelope_plot(
    path: Path, channels: list[ChannelAnalysis], prediction: Prediction | None, harmonics: int
) -> None:
    """Envelope spectra with the predicted ball-passage line and its harmonics."""
    fig, ax = plt.subplots(figsize=(10, 4))
    top = 0.0
    for ch in channels:
        ax.plot(
            ch.envelope.f, ch.envelope.amplitude, lw=0.7, color=COLOURS[ch.role], label=_label(ch)
        )
        # a match's line, its amplitude and its error are found together or not at all
        if (
            ch.passage is not None
            and ch.passage.measured_hz is not None
            and ch.passage.amplitude is not None
        ):
            _found_line(
                ax,
                ch.passage.measured_hz,
                ch.passage.amplitude,
                ch.role,
                f"{ch.role} line {ch.passage.measured_hz:.4g} Hz "
                f"({ch.passage.error_percent:+.2f} %)",
            )
        top = max(top, ch.envelope.f[-1])
    xmax = top
    if prediction is not None:
        f0 = prediction.ball_passage_hz
        _predicted_lines(ax, f0, harmonics, f"predicted ball passage {f0:.4g} Hz and harmonics")
        xmax = min(top, (harmonics + 1.5) * f0)
    ax.set_xlim(0, xmax)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("envelope amplitude [m/s²]")
    ax.set_title(f"Envelope spectra ({channels[0].envelope.resolution:.3g} Hz bins)")
    ax.legend(loc="upper right", fontsize=8)
    _save(fig, path)


#: the most time columns and frequency rows a spectrogram panel draws (a 10-inch panel is
#: about a thousand pixels wide): a long record's columns average consecutive segments, and
#: its rows keep the largest bin of each group, so lines stay visible
SPECTROGRAM_COLUMNS = 400
SPECTROGRAM_ROWS = 1000


def _spectrogram(
    x: np.ndarray, rate: float, nperseg: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(f, t, power) of x in segments of nperseg overlapping by half, at most
    SPECTROGRAM_COLUMNS × SPECTROGRAM_ROWS; a long record is taken a column's segments at a
    time, so memory follows the picture, not the record."""
    hop = nperseg - nperseg // 2
    n_seg = max(1, (x.size - nperseg) // hop + 1)
    per_column = -(-n_seg // SPECTROGRAM_COLUMNS)
    columns, times = [], []
    f = np.zeros(0)
    for first in range(0, n_seg, per_column):
        last = min(n_seg, first + per_column)
        start, stop = first * hop, (last - 1) * hop + nperseg
        f, _, power = scipy.signal.spectrogram(
            x[start:stop], fs=rate, nperseg=nperseg, noverlap=nperseg - hop, scaling="spectrum"
        )
        columns.append(power.mean(axis=1))
        times.append(0.5 * (start + stop) / rate)
    power = np.column_stack(columns)
    per_row = -(-f.size // SPECTROGRAM_ROWS)
    if per_row > 1:
        rows = f.size // per_row
        power = power[: rows * per_row].reshape(rows, per_row, -1).max(axis=1)
        f = f[: rows * per_row : per_row]
    return f, np.asarray(times), power


def spectrogram_plot(path: Path, channels: list[ChannelAnalysis]) -> None:
    """One spectrogram panel per channel (dB re 1 m/s²)."""
    fig, axes = plt.subplots(len(channels), 1, figsize=(10, 3.2 * len(channels)), squeeze=False)
    for ax, ch in zip(axes[:, 0], channels):
        # about SPECTROGRAM_SLICES time slices, never finer in frequency than the Welch bins
        slices = 2 ** int(np.floor(np.log2(max(ch.x.size / SPECTROGRAM_SLICES, 64))))
        nperseg = int(max(64, min(slices, ch.rate / ch.welch.resolution, ch.x.size)))
        f, t, s = _spectrogram(ch.x, ch.rate, nperseg)
        level = 10 * np.log10(2 * s + 1e-30)
        mesh = ax.pcolormesh(
            t,
            f,
            level,
            shading="auto",
            cmap="viridis",
            vmin=level.max() - SPECTROGRAM_RANGE_DB,
            vmax=level.max(),
        )
        fig.colorbar(mesh, ax=ax, label="dB re 1 m/s²")
        ax.set_ylabel("frequency [Hz]")
        ax.set_title(_label(ch), fontsize=9)
    axes[-1, 0].set_xlabel("time [s]")
    _save(fig, path)


def order_plot(
    path: Path, analyses: dict[str, OrderAnalysis], predicted: float | None, harmonics: int
) -> None:
    """Order spectra (top) and envelope order spectra (bottom) of each channel, with the
    predicted ball-passage order and its harmonics marked."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6.5))
    xmax = 0.0
    for role, a in analyses.items():
        top.semilogy(
            a.spectrum.order, a.spectrum.amplitude, lw=0.7, color=COLOURS[role], label=role
        )
        bottom.plot(a.envelope.order, a.envelope.amplitude, lw=0.7, color=COLOURS[role], label=role)
        if (
            a.passage is not None
            and a.passage.order is not None
            and a.passage.amplitude is not None
        ):
            _found_line(
                bottom,
                a.passage.order,
                a.passage.amplitude,
                role,
                f"{role} line at order {a.passage.order:.4g} ({a.passage.error_percent:+.2f} %)",
            )
        xmax = max(xmax, float(a.spectrum.order[-1]))
    if predicted is not None:
        for ax in (top, bottom):
            _predicted_lines(
                ax,
                predicted,
                harmonics,
                f"predicted ball-passage order {predicted:.4g} and harmonics",
            )
        xmax = min(xmax, (harmonics + 1.5) * predicted)
    for ax, what in ((top, "amplitude [m/s²]"), (bottom, "envelope amplitude [m/s²]")):
        ax.set_xlim(0, xmax)
        ax.set_xlabel("order [cycles per shaft revolution]")
        ax.set_ylabel(what)
        ax.legend(loc="upper right", fontsize=8)
    first = next(iter(analyses.values()))
    top.set_title(
        f"Order spectra ({first.spectrum.resolution:.3g} order bins, "
        f"{first.spectrum.revolutions:.4g} revolutions)"
    )
    bottom.set_title("Envelope order spectra")
    _save(fig, path)


def write_figures(
    out: Path,
    channels: list[ChannelAnalysis],
    comparison: Comparison | None,
    prediction: Prediction | None,
    harmonics: int,
) -> dict[str, str]:
    """All four PNGs into ``out``; returns {kind: file name}."""
    time_overlay(out / FIGURES["time"], channels, comparison)
    spectra_overlay(out / FIGURES["spectra"], channels)
    envelope_plot(out / FIGURES["envelope"], channels, prediction, harmonics)
    spectrogram_plot(out / FIGURES["spectrogram"], channels)
    return dict(FIGURES)


#: the twin's figure files, in the order the report shows them
TWIN_FIGURES = {
    "speed": "speed_profile.png",
    "segments": "segment_overlay.png",
    "frf": "frf.png",
    "orders": ORDER_FIGURE,
    "spectra": "spectra_overlay.png",
    "envelope": "envelope_spectrum.png",
}
#: the overlay of a segment shows at most this long a window [s]
SEGMENT_WINDOW = 0.05


def twin_figures(out: Path, result: TwinResult) -> dict[str, str]:
    """The twin's PNGs; returns {kind: file name} of those written."""
    written: dict[str, str] = {}
    t = result.sim.t
    fig, (ax_v, ax_x) = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    ax_v.plot(
        result.run.motion.t,
        result.run.motion.velocity / MM_PER_MIN,
        lw=0.9,
        label="measured (reconstructed)",
    )
    ax_v.plot(t, result.sim.feed_velocity / MM_PER_MIN, lw=0.9, ls="--", label="twin")
    for s in result.segments:
        ax_v.axvspan(s.segment.t_start, s.segment.t_end, color="tab:green", alpha=0.12)
    ax_v.set_ylabel("feed [mm/min]")
    ax_v.legend(loc="upper right", fontsize=8)
    ax_v.set_title("Speed profile (shaded: segments of constant feed)")
    ax_x.plot(t, result.sim.nut_xi, lw=0.9)
    ax_x.set_ylabel("nut position ξ")
    ax_x.set_xlabel("time [s]")
    _save(fig, out / TWIN_FIGURES["speed"])
    written["speed"] = TWIN_FIGURES["speed"]

    segs = result.segments or []
    lag = result.comparison.alignment.lag_samples
    rows = max(1, len(segs))
    fig, axes = plt.subplots(
        rows, 2, figsize=(12, 2.6 * rows), squeeze=False, gridspec_kw={"width_ratios": (3, 2)}
    )
    windows = [(s.segment.t_start, s.segment.feed_velocity) for s in segs] or [(t[0], 0.0)]
    for ax, (t0, feed) in zip(axes[:, 0], windows):
        i = np.flatnonzero((t >= t0) & (t <= t0 + SEGMENT_WINDOW))
        i = i[(i - lag >= 0) & (i - lag < t.size)]
        ax.plot(t[i], result.measured.x[i], lw=0.7, color=COLOURS["measured"], label="measured")
        ax.plot(
            t[i],
            result.simulated.x[i - lag],
            lw=0.7,
            color=COLOURS["sim"],
            alpha=0.85,
            label=f"twin, shifted {result.comparison.alignment.lag * 1e3:+.2f} ms",
        )
        ax.set_title(f"segment at {feed_to_mm_min(feed):+.0f} mm/min", fontsize=9)
        ax.set_ylabel("accel [m/s²]")
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("time [s]")
    for ax, seg in zip(axes[:, 1], segs):  # the segment's spectra, the predicted line marked
        for ch, role in ((seg.measured, "measured"), (seg.simulated, "sim")):
            ax.semilogy(ch.welch.f[1:], ch.welch.amplitude[1:], lw=0.7, color=COLOURS[role])
        if seg.measured.passage is not None:
            ax.axvline(seg.measured.passage.predicted_hz, color="0.4", ls=":", lw=0.8)
        ax.set_title(
            f"spectra ({seg.options.resolution:.3g} Hz bins; dotted: ball passage)", fontsize=9
        )
        ax.set_ylabel("amplitude [m/s²]")
    axes[-1, 1].set_xlabel("frequency [Hz]")
    if not segs:
        axes[0, 1].set_axis_off()
    _save(fig, out / TWIN_FIGURES["segments"])
    written["segments"] = TWIN_FIGURES["segments"]

    # the twin's FRF is computed wherever the measured one is (the measured force)
    if result.frf_measured is not None and result.frf_simulated is not None:
        fig, (ax_h, ax_c) = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
        for frf, role in ((result.frf_measured, "measured"), (result.frf_simulated, "sim")):
            ax_h.semilogy(
                frf.f[1:],
                np.abs(frf.h[1:]),
                lw=0.8,
                color=COLOURS[role],
                label=role.replace("sim", "twin"),
            )
            ax_c.plot(frf.f[1:], frf.coherence[1:], lw=0.8, color=COLOURS[role])
        if result.fit is not None:
            ax_h.semilogy(
                result.fit.f,
                np.abs(result.fit.start_model),
                "k:",
                lw=0.9,
                label="linearised model, start values",
            )
            ax_h.semilogy(
                result.fit.f,
                np.abs(result.fit.fitted_model),
                "k--",
                lw=0.9,
                label="linearised model, first fit",
            )
            for ax in (ax_h, ax_c):
                ax.axvspan(*result.fit.band, color="tab:green", alpha=0.1)
        top = min(result.rate / 2, 4 * (result.fit.band[1] if result.fit else result.rate / 8))
        ax_h.set_xlim(0, top)
        ax_h.set_ylabel("|H1| [m/s² per N]")
        ax_h.set_title("FRF, axial force → worktable acceleration")
        ax_h.legend(loc="upper right", fontsize=8)
        ax_c.set_ylabel("coherence γ²")
        ax_c.set_xlabel("frequency [Hz]")
        _save(fig, out / TWIN_FIGURES["frf"])
        written["frf"] = TWIN_FIGURES["frf"]

    # the two order analyses are made, or refused, together
    if result.orders_measured is not None and result.orders_simulated is not None:
        order_plot(
            out / ORDER_FIGURE,
            {"measured": result.orders_measured, "simulated": result.orders_simulated},
            result.predicted_order,
            3,
        )
        written["orders"] = ORDER_FIGURE
    channels = [result.measured, result.simulated]
    spectra_overlay(out / TWIN_FIGURES["spectra"], channels)
    envelope_plot(out / TWIN_FIGURES["envelope"], channels, None, 0)
    written["spectra"], written["envelope"] = TWIN_FIGURES["spectra"], TWIN_FIGURES["envelope"]
    return written
