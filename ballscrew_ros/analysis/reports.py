# SPDX-License-Identifier: Apache-2.0
"""The reports of the comparison and of the twin: Markdown text made from the results (the
comparison's metrics block, the twin's run), and the same text as a standalone HTML page."""

from __future__ import annotations

import html
from typing import Any

import markdown
import numpy as np

from ballscrew_ros.analysis import twin
from ballscrew_ros.analysis.twin import TwinRun
from ballscrew_ros.units import feed_to_mm_min


def _fmt(value: Any, spec: str = ".4g") -> str:
    return "–" if value is None else format(value, spec)


def _peak_list(peaks: list[dict[str, float]], n: int = 5) -> str:
    return ", ".join(f"{p['hz']:.4g} Hz ({p['amplitude']:.3g})" for p in peaks[:n]) or "none"


def markdown_report(metrics: dict[str, Any], figures: dict[str, str]) -> str:
    """The summary: what was compared, the numbers of metrics.json, the figures."""
    lines = ["# Comparison report", ""]
    pred = metrics.get("prediction")
    feed = metrics.get("feed_mm_min")
    lines.append(
        f"Units: all accelerations in m/s² (converted from the source units listed); "
        f"analysis rate {metrics['rate_hz']:.6g} Hz; offset removal "
        f"`{metrics['offset']}`; band-pass "
        f"{metrics['bandpass_hz'] or 'none'}."
    )
    if feed is not None:
        lines.append(f"Feed: {feed:g} mm/min.")
    if pred:
        lines.append(
            f"Predicted ball passage: **{pred['ball_passage_hz']:.5g} Hz** ({pred['source']})."
        )
    lines += [
        "",
        "## Channels",
        "",
        "| | source | units in | RMS | peak | crest | kurtosis | passage line | error |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for role, ch in metrics["channels"].items():
        bp = ch.get("ball_passage") or {}
        err = bp.get("error_percent")
        lines.append(
            f"| {role} | {ch['source']} [{ch['name']}] | {ch['source_units']} | "
            f"{_fmt(ch['rms'])} | {_fmt(ch['peak'])} | {_fmt(ch['crest_factor'], '.3g')} | "
            f"{_fmt(ch['kurtosis'], '.3g')} | {_fmt(bp.get('measured_hz'), '.5g')} Hz | "
            f"{_fmt(err, '+.2f')} % |"
        )
    lines.append("")
    for role, ch in metrics["channels"].items():
        lines.append(f"- {role}, Welch peaks: {_peak_list(ch['welch_peaks'])}")
        lines.append(f"- {role}, envelope peaks: {_peak_list(ch['envelope_peaks'])}")
    comp = metrics.get("comparison")
    if comp:
        lines += [
            "",
            "## Measured against simulated",
            "",
            f"- lag (simulated shifted to match): {comp['lag_s'] * 1e3:+.3f} ms "
            f"over an overlap of {comp['overlap_s']:.4g} s",
            f"- NRMSE (RMS of the difference / RMS measured): {comp['nrmse']:.4g}",
            f"- correlation: {comp['correlation']:.4f}",
            f"- log-spectral distance {comp['distance_band_hz'][0]:g}–"
            f"{comp['distance_band_hz'][1]:g} Hz: {comp['spectral_distance_db']:.3g} dB",
        ]
        lines += [f"- **warning**: {text}" for text in comp.get("alignment_warnings", [])]
    lines += characteristic_section(metrics.get("characteristic_lines"))
    lines += order_section(metrics.get("orders"))
    frf = metrics.get("frf")
    if frf:
        lines += [
            "",
            "## Frequency response (known excitation)",
            "",
            f"- main peak {frf['peak_hz']:.5g} Hz, |H1| = {frf['peak_magnitude']:.4g} "
            f"{frf['units']}, coherence there {frf['coherence_at_peak']:.3f} "
            f"(mean {frf['mean_coherence']:.3f})",
        ]
    lines += ["", "## Figures", ""]
    lines += [f"![{kind}]({name})" for kind, name in figures.items()]
    return "\n".join(lines) + "\n"


def characteristic_section(
    block: dict[str, Any] | None, heading: str = "## Characteristic lines of the screw (predicted)"
) -> list[str]:
    """Markdown lines of the screw's characteristic lines: predicted, with the strongest
    envelope line of each channel near each (nothing without a screw speed)."""
    if not block:
        return []
    roles = sorted({role for line in block["lines"] for role in line["envelope"]})
    lines = [
        "",
        heading,
        "",
        f"At {block['screw_rpm']:.5g} rpm ({block['source']}); next to each, the strongest "
        f"envelope line within ±{block['search_window_percent']:g} % of it.",
        "",
        "| line | predicted | " + " | ".join(f"{r} envelope" for r in roles) + " |",
        "|---|---|" + "---|" * len(roles),
    ]
    for line in block["lines"]:
        cells = []
        for role in roles:
            m = line["envelope"].get(role)
            cells.append(
                "none" if not m else f"{m['hz']:.5g} Hz ({_fmt(m['error_percent'], '+.2f')} %)"
            )
        lines.append(
            f"| {line['label']} | {line['predicted_hz']:.5g} Hz | " + " | ".join(cells) + " |"
        )
    return lines


def order_section(orders: dict[str, Any] | None) -> list[str]:
    """Markdown lines of the order analysis (nothing without one)."""
    if not orders:
        return []
    pred = orders.get("predicted_ball_passage_order")
    lines = [
        "",
        "## Order analysis",
        "",
        f"Shaft speed from {orders['speed_source']}"
        + (
            f" (mean {orders['shaft_hz_mean']:.4g} rev/s)"
            if np.isfinite(orders["shaft_hz_mean"])
            else ""
        )
        + f"; predicted ball-passage order **{_fmt(pred, '.5g')}**.",
        "",
        "| | strongest orders | envelope orders | passage order found | error |",
        "|---|---|---|---|---|",
    ]
    for role, ch in orders["channels"].items():
        bp = ch.get("ball_passage") or {}
        peaks = ", ".join(f"{p['order']:.4g}" for p in ch["order_peaks"][:4]) or "none"
        env = ", ".join(f"{p['order']:.4g}" for p in ch["envelope_order_peaks"][:4]) or "none"
        lines.append(
            f"| {role} | {peaks} | {env} | {_fmt(bp.get('order'), '.5g')} | "
            f"{_fmt(bp.get('error_percent'), '+.2f')} % |"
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
    orders_block = twin.order_block(run)
    if orders_block:
        lines += order_section(
            {
                "speed_source": "the reconstructed feed motion",
                "shaft_hz_mean": float("nan"),
                **orders_block,
            }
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
