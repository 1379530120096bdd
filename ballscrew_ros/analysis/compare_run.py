# SPDX-License-Identifier: Apache-2.0
"""One comparison run (what ``ballscrew-compare`` does): a measured accelerometer log against a
simulated run, or alone; the metrics block (schema ``ballscrew_ros.compare/1``), the figures and
the report written into a folder.

Units at the edges: ``feed_mm_min`` in mm/min, ``units`` of the measured file (g or m/s²),
``passage_window`` in per cent; everything inside and in the outputs is SI.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ballscrew_ros.analysis import figures, loaders, metrics, orders, reports, signals
from ballscrew_ros.analysis.loaders import Signal
from ballscrew_ros.analysis.metrics import (
    AlignedComparison,
    AnalysisOptions,
    ChannelAnalysis,
    CharacteristicLines,
    CompareResult,
    Comparison,
    FrfPeak,
)
from ballscrew_ros.analysis.orders import OrderResult
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.file_input import check_out_dir
from ballscrew_ros.params import load_params
from ballscrew_ros.schema import check_number
from ballscrew_ros.units import MM_PER_MIN, feed_from_rpm


@dataclass(frozen=True)
class CompareInputs:
    """What to compare and how (the fields are ``ballscrew-compare``'s options)."""

    measured: str
    out: str
    sim: str | None = None
    channel: str | None = None
    sim_channel: str | None = None
    rate: float | None = None
    rate_field: str | None = None
    units: str = "m/s2"
    time_column: str | None = None
    axis: str = "z"
    feed_mm_min: float | None = None
    params: str | None = None
    bearing: str | None = None
    bearing_ring: str = "inner"
    resolution: float = 1.0
    envelope_resolution: float | None = None
    peaks: int = 10
    offset: str = "mean"
    bandpass: str | None = None
    envelope_band: str | None = None
    band: str | None = None
    common_rate: float | None = None
    max_lag: float | None = None
    passage_window: float = 5.0
    harmonics: int = 3
    excitation: str | None = None
    excitation_channel: str | None = None
    frf_band: str | None = None
    timestamp_refine: float = 0.1
    orders: bool = False
    rpm: float | None = None
    speed_channel: str | None = None
    speed_units: str = "mm/min"
    order_resolution: float = 0.02


def _prepare(sig: Signal, rate: float, offset: str, band: tuple[float, float] | None) -> np.ndarray:
    """Resample (anti-aliased), remove the offset, band-pass."""
    x = signals.remove_offset(signals.resample(sig.values, sig.rate, rate), offset)
    return signals.bandpass(x, rate, band) if band is not None else x


def _check_numbers(inp: CompareInputs) -> None:
    """AnalysisError naming an option of a speed, lag or rate that is not finite or is out of
    range: a NaN or infinite --rpm or --feed-mm-min gave NaN lines (null in metrics.json) with
    exit 0, a NaN --common-rate a ValueError traceback, and a NaN or negative --max-lag "no
    correlation (a constant record?)"."""
    options = (
        ("--rpm", inp.rpm, None, "1/min"),
        ("--feed-mm-min", inp.feed_mm_min, None, "mm/min"),
        ("--max-lag", inp.max_lag, 0.0, "s"),
        ("--timestamp-refine", inp.timestamp_refine, 0.0, "s"),
    )
    for option, value, lo, unit in options:
        if value is not None:
            check_number(option, value, lo, unit=unit, error=AnalysisError)
    if inp.common_rate is not None:
        check_number(
            "--common-rate", inp.common_rate, 0.0, lo_open=True, unit="Hz", error=AnalysisError
        )


def run_compare(inp: CompareInputs) -> CompareResult:
    """Load, analyse, compare; write metrics.json, the PNGs, report.md and report.html."""
    options = AnalysisOptions(
        resolution=inp.resolution,
        envelope_resolution=inp.envelope_resolution,
        n_peaks=inp.peaks,
        envelope_band=signals.parse_band(inp.envelope_band) if inp.envelope_band else None,
        distance_band=signals.parse_band(inp.band) if inp.band else None,
        passage_window=inp.passage_window / 100.0,
        harmonics=inp.harmonics,
    )
    if inp.peaks < 1 or inp.harmonics < 0 or not 0 < inp.passage_window < 100:
        raise AnalysisError("--peaks must be ≥ 1, --harmonics ≥ 0, --passage-window in (0, 100)")
    _check_numbers(inp)
    check_out_dir(inp.out, AnalysisError)
    measured = loaders.load_signal(
        inp.measured,
        inp.channel,
        rate=inp.rate,
        rate_field=inp.rate_field,
        units=inp.units,
        time_column=inp.time_column,
        axis=inp.axis,
    )
    sim = (
        loaders.load_signal(inp.sim, inp.sim_channel, units="m/s2", axis=inp.axis)
        if inp.sim
        else None
    )
    rate = inp.common_rate or min(s.rate for s in (measured, sim) if s is not None)
    rate = signals.resampled_rate(measured.rate, rate)
    if inp.common_rate is not None and inp.common_rate > measured.rate:
        raise AnalysisError(
            f"--common-rate {inp.common_rate:g} Hz is above the measured rate {measured.rate:g} Hz"
        )
    bandpass = signals.parse_band(inp.bandpass) if inp.bandpass else None

    feed = (
        inp.feed_mm_min * MM_PER_MIN
        if inp.feed_mm_min is not None
        else (sim.feed_velocity if sim is not None else None)
    )
    if inp.bearing:
        prediction = metrics.bearing_prediction(
            metrics.parse_bearing(inp.bearing), inp.bearing_ring
        )
    elif feed is not None and feed != 0:
        prediction = metrics.screw_prediction(load_params(inp.params), feed)
    else:
        prediction = None

    channels: list[ChannelAnalysis] = []
    for role, sig in (("measured", measured), ("sim", sim)):
        if sig is None:
            continue
        x = _prepare(sig, rate, inp.offset, bandpass)
        channels.append(
            metrics.analyse_channel(
                role,
                x,
                rate,
                name=sig.name,
                source=sig.source,
                source_units=sig.source_units,
                rate_in=sig.rate,
                options=options,
                prediction=prediction,
            )
        )
    aligned_by, start_offset, start = "xcorr", None, measured.start_time
    # two channels: the simulated run was given (inp.sim) and read (sim)
    if sim is not None and inp.sim and metrics.is_bag(inp.measured) and metrics.is_bag(inp.sim):
        overlap = metrics.timestamp_overlap(
            channels[0].x, measured.start_time, channels[1].x, sim.start_time, rate
        )
        channels = [
            metrics.analyse_channel(
                ch.role,
                x,
                rate,
                name=ch.name,
                source=ch.source,
                source_units=ch.source_units,
                rate_in=ch.rate_in,
                options=options,
                prediction=prediction,
            )
            for ch, x in zip(channels, (overlap.measured, overlap.sim), strict=True)
        ]
        aligned_by, start_offset, start = "timestamps+xcorr", overlap.start_offset, overlap.start
    max_lag = (
        inp.max_lag if inp.max_lag is not None or aligned_by == "xcorr" else inp.timestamp_refine
    )
    comparison = (
        _aligned(
            metrics.compare_channels(channels[0], channels[1], options, max_lag),
            aligned_by,
            start_offset,
            max_lag,
        )
        if len(channels) == 2
        else None
    )
    # in this order, so that of two faults in the inputs the same one is reported as before
    lines = _characteristic_lines(inp, feed, channels, options)
    order_result = _orders(inp, channels, rate, start, sim, feed, options) if inp.orders else None
    frf = _frf(inp, inp.excitation, rate, channels[0], options) if inp.excitation else None
    result = CompareResult(
        rate=rate,
        offset=inp.offset,
        bandpass=bandpass,
        feed_velocity=feed,
        prediction=prediction,
        options=options,
        channels=channels,
        comparison=comparison,
        frf=frf,
        lines=lines,
        orders=order_result,
        out=Path(inp.out),
    )
    _write(result)
    return result


def _aligned(
    comparison: Comparison, aligned_by: str, start_offset: float | None, max_lag: float | None
) -> AlignedComparison:
    return AlignedComparison(
        comparison,
        aligned_by,
        start_offset,
        max_lag,
        metrics.alignment_warnings(comparison, max_lag),
    )


def _frf(
    inp: CompareInputs,
    excitation: str,
    rate: float,
    measured: ChannelAnalysis,
    options: AnalysisOptions,
) -> FrfPeak:
    """The FRF H1 of the measured channel against the force in ``excitation`` (--excitation),
    and its main peak."""
    force = loaders.load_signal(
        excitation,
        inp.excitation_channel,
        rate=inp.rate,
        rate_field=inp.rate_field,
        units="N",
        bag_field=loaders.force_field(inp.axis),  # a bag's WrenchStamped, not an Imu
    )
    frf = signals.frf_h1(_prepare(force, rate, "mean", None), measured.x, rate, options.resolution)
    return metrics.frf_peak(frf, signals.parse_band(inp.frf_band) if inp.frf_band else None, "N")


def _write(result: CompareResult) -> None:
    """metrics.json, the PNGs, report.md and report.html into the result's folder."""
    out = result.out
    out.mkdir(parents=True, exist_ok=True)
    metrics.write_metrics(out / "metrics.json", metrics.compare_entry(result))
    drawn = figures.write_figures(
        out,
        result.channels,
        result.comparison.comparison if result.comparison else None,
        result.prediction,
        result.options.harmonics,
    )
    if result.orders is not None:
        figures.order_plot(
            out / figures.ORDER_FIGURE,
            result.orders.channels,
            result.orders.predicted,
            result.options.harmonics,
        )
        drawn["orders"] = figures.ORDER_FIGURE
    summary = reports.markdown_report(result, drawn)
    (out / "report.md").write_text(summary)
    (out / "report.html").write_text(reports.html_report(summary))


def _characteristic_lines(
    inp: CompareInputs,
    feed: float | None,
    channels: list[ChannelAnalysis],
    options: AnalysisOptions,
) -> CharacteristicLines | None:
    """The screw's characteristic lines at the feed (--feed-mm-min or the simulated run's),
    else at --rpm; none for a bearing or without a speed."""
    if inp.bearing:
        return None
    params = load_params(inp.params)
    if feed:
        speed, source = feed, f"the feed {feed / MM_PER_MIN:g} mm/min"
    elif inp.rpm:
        speed, source = feed_from_rpm(inp.rpm, params.geometry.lead), f"--rpm {inp.rpm:g}"
    else:
        return None
    return metrics.characteristic_lines(params, speed, source, channels, options.passage_window)


def _shaft_speed(
    inp: CompareInputs, feed: float | None, lead: float, rate: float, start: float, n: int
) -> tuple[np.ndarray, str]:
    """Shaft speed [rev/s] at n samples (at ``rate`` from the time ``start``)."""
    if inp.speed_channel:
        sig = loaders.load_signal(
            inp.measured,
            inp.speed_channel,
            rate=inp.rate,
            rate_field=inp.rate_field,
            time_column=inp.time_column,
            axis=inp.axis,
            bag_field=loaders.joint_field("velocity"),  # a bag's joint_states [m/s]
        )
        scale = {"rpm": 1 / 60.0, "mm/min": MM_PER_MIN / lead, "m/s": 1 / lead}[inp.speed_units]
        t = start + np.arange(n) / rate
        return (
            np.abs(np.interp(t, sig.times, sig.values)) * scale,
            f"the speed channel {sig.name!r} [{inp.speed_units}]",
        )
    if inp.rpm is not None:
        return np.full(n, abs(inp.rpm) / 60.0), f"--rpm {inp.rpm:g}"
    if inp.bearing:
        return np.full(n, metrics.parse_bearing(inp.bearing).shaft_hz), "the bearing's shaft_hz"
    if feed is not None and feed != 0:
        return np.full(n, abs(feed) / lead), f"the feed {feed / MM_PER_MIN:g} mm/min"
    raise AnalysisError(
        "--orders needs a speed: --rpm, --feed-mm-min, --speed-channel, "
        "--bearing or a simulated run with a feed"
    )


def _orders(
    inp: CompareInputs,
    channels: list[ChannelAnalysis],
    rate: float,
    start: float,
    sim: Signal | None,
    feed: float | None,
    options: AnalysisOptions,
) -> OrderResult:
    """Order analysis of each channel."""
    params = load_params(inp.params)
    lead = params.geometry.lead
    if inp.bearing:
        geometry = metrics.parse_bearing(inp.bearing)
        predicted = geometry.passage_hz(inp.bearing_ring) / geometry.shaft_hz
    else:
        predicted = orders.screw_passage_order(params)
    analyses, shaft_mean, source = {}, 0.0, ""
    for ch in channels:
        if ch.role == "sim" and sim is not None and inp.speed_channel:
            if not sim.feed_velocity:
                continue  # the speed channel is the measured run's; the simulated one's
            speed = np.full(ch.x.size, abs(sim.feed_velocity) / lead)  # is its own feed
        else:
            speed, source_ch = _shaft_speed(inp, feed, lead, rate, start, ch.x.size)
            shaft_mean, source = float(np.mean(speed)), source_ch
        angle = (
            2 * np.pi * np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) / rate)])
        )
        analyses[ch.role] = orders.analyse_orders(
            ch.x,
            angle,
            rate,
            resolution=inp.order_resolution,
            samples_per_rev=orders.samples_per_rev_for(rate, float(np.max(speed))),
            n_peaks=options.n_peaks,
            predicted=predicted,
            window=options.passage_window,
            envelope_band=options.envelope_band,
        )
    return OrderResult(source, shaft_mean, predicted, options.harmonics, analyses)


def summary_lines(result: CompareResult) -> list[str]:
    """The lines ``ballscrew-compare`` prints for a result."""
    lines = []
    for ch in result.channels:
        bp = ch.passage
        line = f"{ch.role}: RMS {ch.stats.rms:.4g} m/s², kurtosis {ch.stats.kurtosis:.3g}"
        if bp is not None and bp.measured_hz is not None:
            line += (
                f"; passage line {bp.measured_hz:.5g} Hz vs predicted "
                f"{bp.predicted_hz:.5g} Hz ({bp.error_percent:+.2f} %)"
            )
        lines.append(line)
    for role, a in (result.orders.channels if result.orders else {}).items():
        m = a.passage
        if m is not None and m.order is not None:
            lines.append(
                f"{role}: passage order {m.order:.5g} vs predicted "
                f"{m.predicted_order:.5g} ({m.error_percent:+.2f} %)"
            )
    if result.lines:
        lines.append(
            "predicted lines (model): "
            + "; ".join(
                f"{line.label} {line.predicted_hz:.5g} Hz"
                + (f" (envelope {f.measured_hz:.5g} Hz)" if (f := line.found("measured")) else "")
                for line in result.lines.lines
            )
        )
    if result.comparison:
        c = result.comparison
        lines.append(
            f"lag {c.comparison.alignment.lag * 1e3:+.3f} ms ({c.aligned_by}), NRMSE "
            f"{c.comparison.nrmse:.4g}, correlation {c.comparison.correlation:.4f}, spectral "
            f"distance {c.comparison.spectral_distance_db:.3g} dB"
        )
        lines += [f"WARNING: {text}" for text in c.warnings]
    return lines
