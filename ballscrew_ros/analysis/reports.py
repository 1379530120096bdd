# SPDX-License-Identifier: Apache-2.0
"""The reports of the comparison and of the twin: Markdown text made from the typed results (the
comparison's, the twin's run), and the same text as a standalone HTML page."""

from __future__ import annotations

import html
from collections.abc import Mapping
from typing import Any

import markdown
import numpy as np

from ballscrew_ros.analysis import metrics, twin
from ballscrew_ros.analysis.metrics import CharacteristicLines, CompareResult
from ballscrew_ros.analysis.orders import OrderAnalysis
from ballscrew_ros.analysis.signals import Peak
from ballscrew_ros.analysis.twin import TwinRun
from ballscrew_ros.units import MM_PER_MIN, feed_to_mm_min


def _fmt(value: Any, spec: str = ".4g") -> str:
    return "–" if value is None else format(value, spec)


def _peak_list(peaks: list[Peak], n: int = 5) -> str:
    return ", ".join(f"{p.hz:.4g} Hz ({p.amplitude:.3g})" for p in peaks[:n]) or "none"


def markdown_report(result: CompareResult, figures: dict[str, str]) -> str:
    """The summary: what was compared, the numbers of metrics.json, the figures."""
    lines = ["# Comparison report", ""]
    pred = result.prediction
    feed = result.feed_velocity
    lines.append(
        f"Units: all accelerations in m/s² (converted from the source units listed); "
        f"analysis rate {result.rate:.6g} Hz; offset removal "
        f"`{result.offset}`; band-pass "
        f"{list(result.bandpass) if result.bandpass else 'none'}."
    )
    if feed is not None:
        lines.append(f"Feed: {feed / MM_PER_MIN:g} mm/min.")
    if pred:
        lines.append(f"Predicted ball passage: **{pred.ball_passage_hz:.5g} Hz** ({pred.source}).")
    lines += [
        "",
        "## Channels",
        "",
        "| | source | units in | RMS | peak | crest | kurtosis | passage line | error |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for ch in result.channels:
        bp, st = ch.passage, ch.stats
        lines.append(
            f"| {ch.role} | {ch.source} [{ch.name}] | {ch.source_units} | "
            f"{_fmt(st.rms)} | {_fmt(st.peak)} | {_fmt(st.crest_factor, '.3g')} | "
            f"{_fmt(st.kurtosis, '.3g')} | {_fmt(bp.measured_hz if bp else None, '.5g')} Hz | "
            f"{_fmt(bp.error_percent if bp else None, '+.2f')} % |"
        )
    lines.append("")
    for ch in result.channels:
        lines.append(f"- {ch.role}, Welch peaks: {_peak_list(ch.welch_peaks)}")
        lines.append(f"- {ch.role}, envelope peaks: {_peak_list(ch.envelope_peaks)}")
    if result.comparison:
        c = result.comparison.comparison
        lo, hi = c.distance_band
        lines += [
            "",
            "## Measured against simulated",
            "",
            f"- lag (simulated shifted to match): {c.alignment.lag * 1e3:+.3f} ms "
            f"over an overlap of {metrics.overlap_s(c, result.rate):.4g} s",
            f"- NRMSE (RMS of the difference / RMS measured): {c.nrmse:.4g}",
            f"- correlation: {c.correlation:.4f}",
            f"- log-spectral distance {lo:g}–{hi:g} Hz: {c.spectral_distance_db:.3g} dB",
        ]
        lines += [f"- **warning**: {text}" for text in result.comparison.warnings]
    lines += characteristic_section(result.lines)
    if result.orders:
        o = result.orders
        lines += order_section(o.speed_source, o.shaft_hz_mean, o.predicted, o.channels)
    frf = result.frf
    if frf:
        lines += [
            "",
            "## Frequency response (known excitation)",
            "",
            f"- main peak {frf.peak_hz:.5g} Hz, |H1| = {frf.peak_magnitude:.4g} "
            f"{frf.units}, coherence there {frf.coherence_at_peak:.3f} "
            f"(mean {frf.mean_coherence:.3f})",
        ]
    lines += ["", "## Figures", ""]
    lines += [f"![{kind}]({name})" for kind, name in figures.items()]
    return "\n".join(lines) + "\n"


def characteristic_section(
    block: CharacteristicLines | None,
    heading: str = "## Characteristic lines of the screw (predicted)",
) -> list[str]:
    """Markdown lines of the screw's characteristic lines: predicted, with the strongest
    envelope line of each channel near each (nothing without a screw speed)."""
    if not block:
        return []
    roles = sorted({role for line in block.lines for role in line.envelope})
    lines = [
        "",
        heading,
        "",
        f"At {block.screw_rpm:.5g} rpm ({block.source}); next to each, the strongest "
        f"envelope line within ±{100.0 * block.window:g} % of it.",
        "",
        "| line | predicted | " + " | ".join(f"{r} envelope" for r in roles) + " |",
        "|---|---|" + "---|" * len(roles),
    ]
    for line in block.lines:
        cells = []
        for role in roles:
            m = line.found(role)
            cells.append(
                "none"
                if m is None
                else f"{m.measured_hz:.5g} Hz ({_fmt(m.error_percent, '+.2f')} %)"
            )
        lines.append(f"| {line.label} | {line.predicted_hz:.5g} Hz | " + " | ".join(cells) + " |")
    return lines


def order_section(
    speed_source: str,
    shaft_hz_mean: float,
    predicted: float,
    channels: Mapping[str, OrderAnalysis],
) -> list[str]:
    """Markdown lines of an order analysis (``shaft_hz_mean`` NaN: not one speed to tell)."""
    lines = [
        "",
        "## Order analysis",
        "",
        f"Shaft speed from {speed_source}"
        + (f" (mean {shaft_hz_mean:.4g} rev/s)" if np.isfinite(shaft_hz_mean) else "")
        + f"; predicted ball-passage order **{_fmt(predicted, '.5g')}**.",
        "",
        "| | strongest orders | envelope orders | passage order found | error |",
        "|---|---|---|---|---|",
    ]
    for role, a in channels.items():
        m = a.passage
        peaks = ", ".join(f"{p.hz:.4g}" for p in a.peaks[:4]) or "none"
        env = ", ".join(f"{p.hz:.4g}" for p in a.envelope_peaks[:4]) or "none"
        lines.append(
            f"| {role} | {peaks} | {env} | {_fmt(m.order if m else None, '.5g')} | "
            f"{_fmt(m.error_percent if m else None, '+.2f')} % |"
        )
    return lines


#: the page's style: readable width, ruled tables, figures no wider than the page
PAGE_STYLE = (
    "body{font-family:sans-serif;max-width:1100px;margin:auto}"
    "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px}"
    "img{max-width:100%}"
)


def html_report(text: str, title: str = "Comparison report") -> str:
    """The Markdown report as a standalone HTML page (python-markdown with its tables): the
    images keep their relative paths, so the page is read next to its PNGs."""
    body = markdown.markdown(text, extensions=["tables"], output_format="html")
    return (
        f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{html.escape(title)}"
        f"</title><style>{PAGE_STYLE}</style></head><body>\n{body}\n</body></html>\n"
    )


def twin_markdown(run: TwinRun, figures: dict[str, str]) -> str:
    """The twin's report: what was driven, the table per segment, the whole run, the fit."""
    result, c = run.result, run.result.comparison
    lines = [
        "# Twin of a measured run",
        "",
        f"Measured run `{result.run.source}` ({result.run.motion_from}), "
        f"{result.sim.t[0]:.4f}–{result.sim.t[-1]:.4f} s; model parameters from "
        f"`{run.params_source}`, nut at ξ = {run.settings.position:g} where the log's "
        f"position is zero; integrator step {result.params.integrator.dt:g} s, analysis rate "
        f"{result.rate:.6g} Hz. Accelerations in m/s², forces in N.",
        "",
        f"![speed profile]({figures['speed']})",
        "",
        "## Segments of constant feed",
        "",
        "| from [s] | to [s] | feed [mm/min] | RMS measured | RMS twin | NRMSE | r | "
        "spectral distance [dB] | ball passage [Hz]: predicted, measured, twin |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in result.segments:
        found = [
            ch.passage.measured_hz if ch.passage is not None else None
            for ch in (s.measured, s.simulated)
        ]
        lines.append(
            f"| {s.segment.t_start:.3f} | {s.segment.t_end:.3f} | "
            f"{feed_to_mm_min(s.segment.feed_velocity):+.0f} | "
            f"{_fmt(s.measured.stats.rms)} | {_fmt(s.simulated.stats.rms)} | "
            f"{_fmt(s.nrmse, '.3g')} | {_fmt(s.correlation, '.3f')} | "
            f"{_fmt(s.spectral_distance_db, '.3g')} | "
            f"{_fmt(s.ball_passage_hz, '.4g')}, {_fmt(found[0], '.4g')}, "
            f"{_fmt(found[1], '.4g')} |"
        )
    if not result.segments:
        lines.append("| – | – | no segment of constant feed | | | | | | |")
    for s in result.segments:
        lines += characteristic_section(
            s.lines,
            f"### Characteristic lines (predicted), {s.segment.t_start:.3f}–"
            f"{s.segment.t_end:.3f} s",
        )
    lines += [
        "",
        f"![segments]({figures['segments']})",
        "",
        "## The whole run",
        "",
        f"- lag (twin shifted to match): {c.alignment.lag * 1e3:+.3f} ms "
        f"({c.alignment.lag_samples} samples)",
        f"- NRMSE {c.nrmse:.4g}, correlation {c.correlation:.4f} over {result.overlap:.4g} s",
        f"- log-spectral distance: {c.spectral_distance_db:.3g} dB",
    ]
    frf = twin.frf_peaks(run)
    if frf:
        lines += [
            "",
            "## Frequency response, force → acceleration",
            "",
            "| | peak [Hz] | peak |H1| | coherence at peak | mean coherence |",
            "|---|---|---|---|---|",
        ]
        for role, f in frf.items():
            lines.append(
                f"| {role} | {f['peak_hz']:.5g} | {f['peak_magnitude']:.4g} | "
                f"{f['coherence_at_peak']:.3f} | {f['mean_coherence']:.3f} |"
            )
        lines += ["", f"![frf]({figures['frf']})"]
    if result.fitted:
        how = (
            [
                f"FRF fit band {result.fit.band[0]:.4g}–{result.fit.band[1]:.4g} Hz (linearised "
                "model, corrected for its bias against the nonlinear twin)"
            ]
            if result.fit
            else []
        )
        if any(v.key == "contact.slip_factor" for v in result.fitted):
            how.append("the slip from the ball-passage order found in the envelope order spectrum")
        lines += [
            "",
            "## Identified parameters",
            "",
            "; ".join(how) + "; the time-domain check is the comparison above, made with "
            f"these values. Written to `{run.params_file}`.",
            "",
            "| parameter | start | fitted | σ |",
            "|---|---|---|---|",
        ]
        lines += [
            f"| `{v.key}` | {v.start:.5g} | **{v.value:.5g}** | {v.sigma:.2g} |"
            for v in result.fitted
        ]
    if result.orders_measured is not None and result.orders_simulated is not None:
        lines += order_section(
            "the reconstructed feed motion",
            float("nan"),
            result.predicted_order,
            {"measured": result.orders_measured, "simulated": result.orders_simulated},
        )
        lines += ["", f"![orders]({figures['orders']})"]
    else:
        lines += ["", "Order analysis: the run covers too few screw revolutions."]
    lines += [
        "",
        "## Spectra",
        "",
        f"![spectra]({figures['spectra']})",
        f"![envelope]({figures['envelope']})",
    ]
    return "\n".join(lines) + "\n"
