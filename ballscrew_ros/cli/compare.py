"""ballscrew-compare: a measured accelerometer log against a simulated run (or alone).

Writes metrics.json, four PNGs, report.md and report.html into --out. Units at the edges:
--feed-mm-min in mm/min, --units of the measured file (g or m/s²); everything inside and in the
outputs is SI.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ballscrew_ros.analysis import loaders, metrics, orders, report, signals
from ballscrew_ros.analysis.loaders import LoadError, Signal
from ballscrew_ros.analysis.metrics import AnalysisOptions, ChannelAnalysis
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.params import ParameterError, load_params

PROG = "ballscrew-compare"
MM_MIN = 1e-3 / 60.0    # 1 mm/min in m/s


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--measured", required=True, metavar="FILE",
                   help="measured log: .csv/.tsv/.txt, .mat, .wav, .mcap or a bag folder")
    p.add_argument("--sim", metavar="FILE",
                   help="simulated run: a bag recorded by the node, or the simulator's output "
                        "folder (timeseries.npz/.csv)")
    p.add_argument("--channel", metavar="NAME",
                   help="measured channel: column name or index, .mat variable or struct field "
                        "(bearing.gs), or bag topic")
    p.add_argument("--sim-channel", metavar="NAME",
                   help="simulated channel (default: the worktable's z acceleration)")
    p.add_argument("--rate", type=float, metavar="HZ",
                   help="sample rate of the measured file when it has no time column "
                        "(overrides one)")
    p.add_argument("--rate-field", metavar="NAME", help=".mat field holding the sample rate")
    p.add_argument("--units", choices=("g", "m/s2"), default="m/s2",
                   help="units of the measured channel (default m/s2)")
    p.add_argument("--time-column", metavar="NAME", help="time column of a table [s]")
    p.add_argument("--axis", choices=("x", "y", "z"), default="z",
                   help="axis of a bag's acceleration vector (default z)")
    p.add_argument("--feed-mm-min", type=float, metavar="V",
                   help="feed speed of the run [mm/min] (default: the simulated run's mean)")
    p.add_argument("--params", metavar="FILE", help="model parameter YAML for the prediction")
    p.add_argument("--bearing", "--bearing-geometry", dest="bearing", metavar="SPEC",
                   help="predict for a radial ball bearing instead of the ball screw: "
                        "balls=8,ball_mm=5.969,pitch_mm=31.623,angle_deg=0,shaft_hz=25")
    p.add_argument("--bearing-ring", choices=("inner", "outer"), default="inner",
                   help="passage over which ring of --bearing (default inner, the rotating one)")
    p.add_argument("--out", required=True, metavar="DIR", help="report folder (created)")
    p.add_argument("--resolution", type=float, default=1.0, metavar="HZ",
                   help="Welch bin width (default 1 Hz); the record must last 1/HZ or longer")
    p.add_argument("--envelope-resolution", type=float, metavar="HZ",
                   help="envelope-spectrum bin width (default: --resolution)")
    p.add_argument("--peaks", type=int, default=10, metavar="N", help="peaks listed (default 10)")
    p.add_argument("--offset", choices=signals.OFFSET_MODES, default="mean",
                   help="offset removal: mean (DC), linear, gravity (1 g), none (default mean)")
    p.add_argument("--bandpass", metavar="LO:HI", help="band-pass both records first [Hz]")
    p.add_argument("--envelope-band", metavar="LO:HI",
                   help="band-pass before the envelope, around a carrier resonance [Hz]")
    p.add_argument("--band", metavar="LO:HI",
                   help="band of the spectral distance [Hz] (default: 0 to Nyquist)")
    p.add_argument("--common-rate", type=float, metavar="HZ",
                   help="analysis rate (default: the lower of the two records' rates)")
    p.add_argument("--max-lag", type=float, metavar="S",
                   help="largest time shift the alignment may use [s] (default: any)")
    p.add_argument("--passage-window", type=float, default=5.0, metavar="PCT",
                   help="search the passage line within ± PCT %% of the prediction (default 5)")
    p.add_argument("--harmonics", type=int, default=3, metavar="N",
                   help="predicted harmonics marked on the envelope plot (default 3)")
    p.add_argument("--excitation", metavar="FILE",
                   help="known excitation (force) record, for the FRF H1 and coherence")
    p.add_argument("--excitation-channel", metavar="NAME", help="channel of --excitation")
    p.add_argument("--frf-band", metavar="LO:HI", help="band searched for the FRF peak [Hz]")
    p.add_argument("--timestamp-refine", type=float, default=0.1, metavar="S",
                   help="two bags are aligned by their timestamps first; the cross-correlation "
                        "then searches ± S seconds (default 0.1; --max-lag overrides)")
    o = p.add_argument_group("order analysis")
    o.add_argument("--orders", action="store_true",
                   help="order spectra (computed order tracking) of the envelope and the record, "
                        "with the predicted ball-passage order marked")
    o.add_argument("--rpm", type=float, metavar="RPM",
                   help="shaft (screw) speed [1/min] (default: from --feed-mm-min, the "
                        "bearing's shaft_hz or the simulated run)")
    o.add_argument("--speed-channel", metavar="NAME",
                   help="a column/field/topic of the measured file with the speed over time")
    o.add_argument("--speed-units", choices=("rpm", "mm/min", "m/s"), default="mm/min",
                   help="units of --speed-channel: shaft rpm or worktable feed (default mm/min)")
    o.add_argument("--order-resolution", type=float, default=0.02, metavar="ORDERS",
                   help="order-spectrum bin width [orders] (default 0.02)")
    return p


def _prepare(sig: Signal, rate: float, offset: str,
             band: tuple[float, float] | None) -> np.ndarray:
    """Resample (anti-aliased), remove the offset, band-pass."""
    x = signals.remove_offset(signals.resample(sig.values, sig.rate, rate), offset)
    return signals.bandpass(x, rate, band) if band is not None else x


def run(args: argparse.Namespace) -> int:
    options = AnalysisOptions(
        resolution=args.resolution, envelope_resolution=args.envelope_resolution,
        n_peaks=args.peaks,
        envelope_band=signals.parse_band(args.envelope_band) if args.envelope_band else None,
        distance_band=signals.parse_band(args.band) if args.band else None,
        passage_window=args.passage_window / 100.0, harmonics=args.harmonics)
    if args.peaks < 1 or args.harmonics < 0 or not 0 < args.passage_window < 100:
        raise AnalysisError("--peaks must be ≥ 1, --harmonics ≥ 0, --passage-window in (0, 100)")
    measured = loaders.load_signal(args.measured, args.channel, rate=args.rate,
                                   rate_field=args.rate_field, units=args.units,
                                   time_column=args.time_column, axis=args.axis)
    sim = (loaders.load_signal(args.sim, args.sim_channel, units="m/s2", axis=args.axis)
           if args.sim else None)
    rate = args.common_rate or min(s.rate for s in (measured, sim) if s is not None)
    rate = signals.resampled_rate(measured.rate, rate)
    if args.common_rate is not None and args.common_rate > measured.rate:
        raise AnalysisError(f"--common-rate {args.common_rate:g} Hz is above the measured "
                            f"rate {measured.rate:g} Hz")
    bandpass = signals.parse_band(args.bandpass) if args.bandpass else None

    feed = args.feed_mm_min * MM_MIN if args.feed_mm_min is not None else (
        sim.feed_velocity if sim is not None else None)
    if args.bearing:
        prediction = metrics.bearing_prediction(metrics.parse_bearing(args.bearing),
                                                args.bearing_ring)
    elif feed is not None and feed != 0:
        prediction = metrics.screw_prediction(load_params(args.params), feed)
    else:
        prediction = None

    channels: list[ChannelAnalysis] = []
    for role, sig in (("measured", measured), ("sim", sim)):
        if sig is None:
            continue
        x = _prepare(sig, rate, args.offset, bandpass)
        channels.append(metrics.analyse_channel(
            role, x, rate, name=sig.name, source=sig.source, source_units=sig.source_units,
            rate_in=sig.rate, options=options, prediction=prediction))
    aligned_by, start_offset, start = "xcorr", None, measured.start_time
    if len(channels) == 2 and metrics.is_bag(args.measured) and metrics.is_bag(args.sim):
        overlap = metrics.timestamp_overlap(channels[0].x, measured.start_time, channels[1].x,
                                            sim.start_time, rate)
        channels = [metrics.analyse_channel(
            ch.role, x, rate, name=ch.name, source=ch.source, source_units=ch.source_units,
            rate_in=ch.rate_in, options=options, prediction=prediction)
            for ch, x in zip(channels, (overlap.measured, overlap.sim))]
        aligned_by, start_offset, start = "timestamps+xcorr", overlap.start_offset, overlap.start
    max_lag = args.max_lag if args.max_lag is not None or aligned_by == "xcorr" else \
        args.timestamp_refine
    comparison = (metrics.compare_channels(channels[0], channels[1], options, max_lag)
                  if len(channels) == 2 else None)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = {
        "schema": metrics.SCHEMA, "units": "m/s^2", "rate_hz": rate, "offset": args.offset,
        "bandpass_hz": list(bandpass) if bandpass else None,
        "feed_mm_min": feed / MM_MIN if feed is not None else None,
        "prediction": None if prediction is None else {
            "ball_passage_hz": prediction.ball_passage_hz, "source": prediction.source,
            "harmonics_hz": [k * prediction.ball_passage_hz
                             for k in range(1, options.harmonics + 1)]},
        "channels": {ch.role: metrics.channel_entry(ch, options) for ch in channels},
        "comparison": metrics.comparison_entry(comparison, rate) if comparison else None,
        "frf": None,
    }
    if comparison:
        result["comparison"].update(aligned_by=aligned_by, start_offset_s=start_offset)
    order_analyses = _orders(args, channels, rate, start, sim, feed, options) \
        if args.orders else None
    if order_analyses is not None:
        result["orders"], analyses, predicted = order_analyses
    if args.excitation:
        force = loaders.load_signal(args.excitation, args.excitation_channel, rate=args.rate,
                                    rate_field=args.rate_field, units="N")
        frf = signals.frf_h1(_prepare(force, rate, "mean", None), channels[0].x, rate,
                             options.resolution)
        result["frf"] = metrics.frf_entry(
            frf, signals.parse_band(args.frf_band) if args.frf_band else None, "N")
    metrics.write_metrics(out / "metrics.json", result)
    figures = report.write_figures(out, channels, comparison, prediction, options.harmonics)
    if order_analyses is not None:
        report.order_plot(out / report.ORDER_FIGURE, analyses, predicted, options.harmonics)
        figures["orders"] = report.ORDER_FIGURE
    summary = report.markdown_report(result, figures)
    (out / "report.md").write_text(summary)
    (out / "report.html").write_text(report.html_report(summary))
    _summary(result, out)
    return 0


def _shaft_speed(args: argparse.Namespace, feed: float | None, lead: float, rate: float,
                 start: float, n: int) -> tuple[np.ndarray, str]:
    """Shaft speed [rev/s] at n samples (at ``rate`` from the time ``start``)."""
    if args.speed_channel:
        sig = loaders.load_signal(args.measured, args.speed_channel, rate=args.rate,
                                  rate_field=args.rate_field, time_column=args.time_column,
                                  axis=args.axis)
        scale = {"rpm": 1 / 60.0, "mm/min": MM_MIN / lead, "m/s": 1 / lead}[args.speed_units]
        t = start + np.arange(n) / rate
        return (np.abs(np.interp(t, sig.times, sig.values)) * scale,
                f"the speed channel {sig.name!r} [{args.speed_units}]")
    if args.rpm is not None:
        return np.full(n, abs(args.rpm) / 60.0), f"--rpm {args.rpm:g}"
    if args.bearing:
        return np.full(n, metrics.parse_bearing(args.bearing).shaft_hz), "the bearing's shaft_hz"
    if feed is not None and feed != 0:
        return np.full(n, abs(feed) / lead), f"the feed {feed / MM_MIN:g} mm/min"
    raise AnalysisError("--orders needs a speed: --rpm, --feed-mm-min, --speed-channel, "
                        "--bearing or a simulated run with a feed")


def _orders(args: argparse.Namespace, channels: list[ChannelAnalysis], rate: float,
            start: float, sim: Signal | None, feed: float | None,
            options: AnalysisOptions) -> tuple[dict, dict, float]:
    """Order analysis of each channel: (metrics block, analyses by role, predicted order)."""
    params = load_params(args.params)
    lead = params.geometry.lead
    if args.bearing:
        geometry = metrics.parse_bearing(args.bearing)
        predicted = geometry.passage_hz(args.bearing_ring) / geometry.shaft_hz
    else:
        predicted = orders.screw_passage_order(params)
    analyses, shaft_mean, source = {}, 0.0, ""
    for ch in channels:
        if ch.role == "sim" and args.speed_channel:
            if not sim.feed_velocity:
                continue      # the speed channel is the measured run's; the simulated one's
            speed = np.full(ch.x.size, abs(sim.feed_velocity) / lead)   # is its own feed
        else:
            speed, source_ch = _shaft_speed(args, feed, lead, rate, start, ch.x.size)
            shaft_mean, source = float(np.mean(speed)), source_ch
        angle = 2 * np.pi * np.concatenate(
            [[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) / rate)])
        analyses[ch.role] = orders.analyse_orders(
            ch.x, angle, rate, resolution=args.order_resolution,
            samples_per_rev=orders.samples_per_rev_for(rate, float(np.max(speed))),
            n_peaks=options.n_peaks, predicted=predicted, window=options.passage_window,
            envelope_band=options.envelope_band)
    block = {"speed_source": source, "shaft_hz_mean": shaft_mean,
             "predicted_ball_passage_order": predicted,
             "harmonics_orders": [k * predicted for k in range(1, options.harmonics + 1)],
             "channels": {role: orders.order_entry(a) for role, a in analyses.items()}}
    return block, analyses, predicted


def _summary(result: dict, out: Path) -> None:
    for role, ch in result["channels"].items():
        bp = ch.get("ball_passage")
        line = f"{role}: RMS {ch['rms']:.4g} m/s², kurtosis {ch['kurtosis']:.3g}"
        if bp and bp["measured_hz"] is not None:
            line += (f"; passage line {bp['measured_hz']:.5g} Hz vs predicted "
                     f"{bp['predicted_hz']:.5g} Hz ({bp['error_percent']:+.2f} %)")
        print(line)
    for role, ch in (result.get("orders") or {}).get("channels", {}).items():
        bp = ch["ball_passage"] or {}
        if bp.get("order") is not None:
            print(f"{role}: passage order {bp['order']:.5g} vs predicted "
                  f"{bp['predicted_order']:.5g} ({bp['error_percent']:+.2f} %)")
    if result["comparison"]:
        c = result["comparison"]
        print(f"lag {c['lag_s'] * 1e3:+.3f} ms ({c['aligned_by']}), NRMSE {c['nrmse']:.4g}, "
              f"correlation {c['correlation']:.4f}, spectral distance "
              f"{c['spectral_distance_db']:.3g} dB")
    print(f"report: {out / 'report.md'}")


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except (LoadError, AnalysisError, ParameterError, OSError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
