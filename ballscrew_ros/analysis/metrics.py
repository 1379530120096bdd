# SPDX-License-Identifier: Apache-2.0
"""The numbers of a comparison: per-channel metrics, predicted ball-passage lines, the distances
between a measured and a simulated record, a comparison run's typed result (CompareResult), and
metrics.json, made from that result only where it is written (compare_entry).

metrics.json (``schema: ballscrew_ros.compare/1``; SI units, accelerations in m/s², NaN → null)::

    schema, units, rate_hz (common analysis rate), offset, bandpass_hz [lo, hi] | null,
    feed_mm_min | null,
    prediction: {ball_passage_hz, source, harmonics_hz: [f, 2f, …]} | null,
    channels: {measured: ENTRY, sim: ENTRY (with --sim)},
    comparison: {lag_s, lag_samples, overlap_s, nrmse, correlation, spectral_distance_db,
                 distance_band_hz, aligned_by (timestamps+xcorr | xcorr),
                 start_offset_s (bags: simulated first stamp − measured first stamp),
                 lag_window_s (the ± search window, null: the whole record),
                 alignment_warnings: [text] (empty: the alignment is trustworthy)} | null,
    orders (with --orders): {speed_source, shaft_hz_mean, predicted_ball_passage_order,
                 harmonics_orders, channels: {measured|sim: {resolution_orders, revolutions,
                 order_peaks: [{order, amplitude}], envelope_order_peaks: [{order, amplitude}],
                 ball_passage: {predicted_order, order, amplitude, error_percent} | null}}},
    frf: {units, peak_hz, peak_magnitude, coherence_at_peak, mean_coherence, band_hz} | null,
    characteristic_lines (a screw at --feed-mm-min, --rpm or the simulated feed): {source,
                 screw_rpm, search_window_percent, lines: [{name, label, predicted_hz,
                 envelope: {measured|sim: {hz, amplitude, error_percent} | null}}]} | null

    ENTRY: name, source, source_units (g | m/s2), units, rate_in_hz, rate_hz, samples,
    duration_s, rms, peak, crest_factor, kurtosis (Pearson, 3 for Gaussian),
    welch_resolution_hz, welch_peaks: [{hz, amplitude}] strongest first,
    envelope_resolution_hz, envelope_band_hz, envelope_peaks: [{hz, amplitude}] strongest first,
    ball_passage: {predicted_hz, measured_hz, amplitude, error_percent,
                   search_window_percent} | null

Amplitudes are peak amplitudes (a sinusoid A sin ωt shows as A). The lag is how far the
simulated record is delayed to match the measured one; NRMSE is RMS(sim − measured) / RMS(measured)
over the aligned overlap. Two bags are first put on their shared clock (their common time span)
and the cross-correlation then only refines: lag_s is then the delay between the two timelines;
the spectral distance is the RMS of 10 log10(PSD_sim / PSD_measured)
over the band, in dB.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros.analysis import orders, signals
from ballscrew_ros.analysis.signals import AnalysisError, Peak, Spectrum
from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.frequencies import LABELS, characteristic_frequencies
from ballscrew_ros.params import ModelParams
from ballscrew_ros.schema import check_number
from ballscrew_ros.units import MM_PER_MIN

#: metrics.json format tag
SCHEMA = "ballscrew_ros.compare/1"


@dataclass(frozen=True)
class AnalysisOptions:
    """What to compute and how finely."""

    resolution: float = 1.0  # Welch bin width [Hz]
    envelope_resolution: float | None = None  # envelope bin width [Hz]; None: resolution
    n_peaks: int = 10  # peaks listed per spectrum
    envelope_band: tuple[float, float] | None = None  # band-pass before the envelope [Hz]
    distance_band: tuple[float, float] | None = None  # spectral distance band [Hz]; None: all
    passage_window: float = 0.05  # search ± this fraction of the prediction
    harmonics: int = 3  # predicted lines marked: f, 2f, … [count]

    @property
    def envelope_bin(self) -> float:
        return self.envelope_resolution or self.resolution


@dataclass(frozen=True)
class Prediction:
    """The ball-passage line the model (or a bearing's geometry) predicts."""

    ball_passage_hz: float
    source: str  # what the prediction comes from
    feed_velocity: float | None  # [m/s], for a ball screw


def screw_prediction(params: ModelParams, feed_velocity: float) -> Prediction:
    """f_bp = ω_m/Δφ of the ball screw at a worktable feed [m/s] (MODEL.md §3)."""
    hz = build_model(params).ball_passage_hz(feed_velocity)
    return Prediction(
        hz, f"ball screw model, slip_factor {params.contact.slip_factor:g}", feed_velocity
    )


@dataclass(frozen=True)
class BearingGeometry:
    """A radial ball bearing, for logs that are not of a ball screw (SI units)."""

    balls: int
    ball_diameter: float  # [m]
    pitch_diameter: float  # [m]
    contact_angle: float  # [rad]
    shaft_hz: float  # inner-ring speed [Hz], outer ring fixed

    def passage_hz(self, ring: str = "inner") -> float:
        """Balls passing a point of the inner (rotating) or outer (fixed) ring per second:
        (n/2) f_s (1 ± (d/D) cos α)."""
        ratio = self.ball_diameter / self.pitch_diameter * math.cos(self.contact_angle)
        sign = {"inner": 1.0, "outer": -1.0}.get(ring)
        if sign is None:
            raise AnalysisError(f"bearing ring {ring!r}: expected inner or outer")
        return 0.5 * self.balls * self.shaft_hz * (1.0 + sign * ratio)


#: --bearing keys (the edges' units, converted to SI here)
BEARING_KEYS = ("balls", "ball_mm", "pitch_mm", "angle_deg", "shaft_hz")


def parse_bearing(text: str) -> BearingGeometry:
    """``balls=8,ball_mm=5.969,pitch_mm=31.623,angle_deg=0,shaft_hz=25`` → BearingGeometry."""
    values: dict[str, float] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in BEARING_KEYS:
            raise AnalysisError(f"--bearing {text!r}: expected {'=…,'.join(BEARING_KEYS)}=…")
        # finite, and balls whole: a NaN or infinite value gave NaN lines (null in
        # metrics.json) with exit 0, balls=8.7 ran as 8 balls, balls=1e400 an OverflowError
        where = f"--bearing {key}"
        number = check_number(where, value.strip(), parse_text=True, error=AnalysisError)
        values[key] = check_number(where, number, whole=key == "balls", error=AnalysisError)
    missing = [k for k in BEARING_KEYS if k not in values]
    if missing:
        raise AnalysisError(f"--bearing: missing {', '.join(missing)}")
    if (
        values["balls"] < 1
        or values["ball_mm"] <= 0
        or values["pitch_mm"] <= values["ball_mm"]
        or values["shaft_hz"] <= 0
    ):
        raise AnalysisError(
            f"--bearing {text!r}: needs balls ≥ 1, 0 < ball_mm < pitch_mm, shaft_hz > 0"
        )
    return BearingGeometry(
        int(values["balls"]),
        values["ball_mm"] * 1e-3,
        values["pitch_mm"] * 1e-3,
        math.radians(values["angle_deg"]),
        values["shaft_hz"],
    )


def bearing_prediction(geometry: BearingGeometry, ring: str = "inner") -> Prediction:
    return Prediction(
        geometry.passage_hz(ring), f"bearing geometry, passage over the {ring} ring", None
    )


@dataclass(frozen=True)
class PassageMatch:
    predicted_hz: float
    measured_hz: float | None
    amplitude: float | None
    error_percent: float | None  # (measured − predicted)/predicted × 100


def passage_match(envelope: Spectrum, predicted_hz: float, window: float) -> PassageMatch:
    """The strongest envelope line within ±window·f of the prediction, and its error."""
    peak = signals.strongest_peak_in(
        envelope, predicted_hz * (1 - window), predicted_hz * (1 + window)
    )
    if peak is None:
        return PassageMatch(predicted_hz, None, None, None)
    return PassageMatch(
        predicted_hz, peak.hz, peak.amplitude, 100.0 * (peak.hz - predicted_hz) / predicted_hz
    )


@dataclass(frozen=True)
class ChannelAnalysis:
    """One channel after preprocessing, with what was computed from it."""

    role: str  # measured | sim
    name: str
    source: str
    source_units: str
    rate_in: float  # the file's sample rate [Hz]
    rate: float  # the analysis rate [Hz]
    x: np.ndarray  # preprocessed samples [m/s²]
    stats: signals.WaveformStats
    welch: Spectrum
    envelope: Spectrum
    welch_peaks: list[Peak]
    envelope_peaks: list[Peak]
    passage: PassageMatch | None


def analyse_channel(
    role: str,
    x: np.ndarray,
    rate: float,
    *,
    name: str,
    source: str,
    source_units: str,
    rate_in: float,
    options: AnalysisOptions,
    prediction: Prediction | None,
) -> ChannelAnalysis:
    welch = signals.amplitude_spectrum(x, rate, options.resolution)
    env = signals.envelope_spectrum(x, rate, options.envelope_bin, options.envelope_band)
    match = (
        passage_match(env, prediction.ball_passage_hz, options.passage_window)
        if prediction is not None
        else None
    )
    return ChannelAnalysis(
        role=role,
        name=name,
        source=source,
        source_units=source_units,
        rate_in=rate_in,
        rate=rate,
        x=x,
        stats=signals.waveform_stats(x),
        welch=welch,
        envelope=env,
        welch_peaks=signals.spectral_peaks(welch, options.n_peaks),
        envelope_peaks=signals.spectral_peaks(env, options.n_peaks),
        passage=match,
    )


@dataclass(frozen=True)
class CharacteristicLine:
    """One predicted line and, by channel role, the envelope line searched near it (None: the
    line is at 0 Hz, nothing to search)."""

    name: str
    label: str
    predicted_hz: float
    envelope: dict[str, PassageMatch | None]

    def found(self, role: str) -> PassageMatch | None:
        """The envelope line found near this one in a channel (None: none within the window)."""
        m = self.envelope.get(role)
        return None if m is None or m.measured_hz is None else m


@dataclass(frozen=True)
class CharacteristicLines:
    """The screw's characteristic lines at one speed, each with what the channels show near it."""

    source: str
    screw_rpm: float
    window: float  # searched within ± this fraction of each line
    lines: list[CharacteristicLine]


def characteristic_lines(
    params: ModelParams,
    feed_velocity: float,
    speed_source: str,
    channels: list[ChannelAnalysis],
    window: float,
) -> CharacteristicLines:
    """The screw's characteristic lines at a feed [m/s] (model/frequencies.py), each with the
    strongest envelope line of every channel within ±window of it: predictions only, apart
    from the ball-passage match of each channel (which this leaves as it is)."""
    lines = characteristic_frequencies(build_model(params), feed_velocity).as_dict()
    return CharacteristicLines(
        source=f"ball screw model, slip_factor {params.contact.slip_factor:g}, "
        f"speed from {speed_source}",
        screw_rpm=60.0 * abs(feed_velocity) / params.geometry.lead,
        window=window,
        lines=[
            CharacteristicLine(
                name,
                LABELS[name],
                hz,
                {
                    ch.role: passage_match(ch.envelope, hz, window) if hz > 0 else None
                    for ch in channels
                },
            )
            for name, hz in lines.items()
        ],
    )


def characteristic_entry(block: CharacteristicLines) -> dict[str, Any]:
    """The characteristic_lines block of metrics.json (and of a twin segment)."""
    return {
        "source": block.source,
        "screw_rpm": block.screw_rpm,
        "search_window_percent": 100.0 * block.window,
        "lines": [
            {
                "name": line.name,
                "label": line.label,
                "predicted_hz": line.predicted_hz,
                "envelope": {
                    role: None
                    if (m := line.found(role)) is None
                    else {
                        "hz": m.measured_hz,
                        "amplitude": m.amplitude,
                        "error_percent": m.error_percent,
                    }
                    for role in line.envelope
                },
            }
            for line in block.lines
        ],
    }


@dataclass(frozen=True)
class Comparison:
    """Measured against simulated after alignment (the measured record is the reference)."""

    alignment: signals.Alignment
    nrmse: float
    correlation: float
    distance_band: tuple[float, float]
    spectral_distance_db: float


def compare_channels(
    measured: ChannelAnalysis,
    sim: ChannelAnalysis,
    options: AnalysisOptions,
    max_lag: float | None = None,
) -> Comparison:
    """Lag by cross-correlation, then NRMSE and correlation over the overlap, and the
    log-spectral distance of the Welch PSDs in a band."""
    if not math.isclose(measured.rate, sim.rate, rel_tol=1e-9):
        raise AnalysisError("compare_channels needs both channels at one rate")
    al = signals.align(measured.x, sim.x, measured.rate, max_lag)
    band = options.distance_band or (0.0, measured.rate / 2)
    signals.check_band(band, measured.rate, "spectral-distance band")
    f, p_meas = signals.power_spectral_density(measured.x, measured.rate, options.resolution)
    _, p_sim = signals.power_spectral_density(sim.x, sim.rate, options.resolution)
    return Comparison(
        alignment=al,
        nrmse=signals.nrmse(al.reference, al.other),
        correlation=signals.correlation(al.reference, al.other),
        distance_band=band,
        spectral_distance_db=signals.spectral_distance_db(f, p_meas, p_sim, band),
    )


def is_bag(path: str | Path) -> bool:
    """A rosbag2 bag (folder or .mcap/.db3 file): its samples carry timestamps of a clock that
    other bags of the same system share."""
    path = Path(path)
    if path.is_dir():
        return (path / "metadata.yaml").exists() or any(path.glob("*.mcap"))
    return path.suffix.lower() in (".mcap", ".db3")


@dataclass(frozen=True)
class TimeOverlap:
    """Two records cut to the time span both cover, on one clock."""

    measured: np.ndarray
    sim: np.ndarray
    start: float  # time of the first sample of both [s]
    start_offset: float  # the simulated record's first stamp minus the measured one's [s]


def timestamp_overlap(
    measured: np.ndarray, measured_start: float, sim: np.ndarray, sim_start: float, rate: float
) -> TimeOverlap:
    """Both records (at ``rate``) on their common time span, the simulated one interpolated
    onto the measured one's sample times."""
    t_meas = measured_start + np.arange(measured.size) / rate
    t_sim = sim_start + np.arange(sim.size) / rate
    lo, hi = max(t_meas[0], t_sim[0]), min(t_meas[-1], t_sim[-1])
    keep = (t_meas >= lo - 1e-9 / rate) & (t_meas <= hi + 1e-9 / rate)
    if hi <= lo or np.count_nonzero(keep) < 2:
        raise AnalysisError(
            f"the records' timestamps do not overlap (measured {t_meas[0]:.6f}–{t_meas[-1]:.6f} "
            f"s, simulated {t_sim[0]:.6f}–{t_sim[-1]:.6f} s)"
        )
    t = t_meas[keep]
    return TimeOverlap(
        measured=measured[keep],
        sim=np.interp(t, t_sim, sim),
        start=float(t[0]),
        start_offset=sim_start - measured_start,
    )


def _peaks(peaks: list[Peak]) -> list[dict[str, float]]:
    return [{"hz": p.hz, "amplitude": p.amplitude} for p in peaks]


def channel_entry(ch: ChannelAnalysis, options: AnalysisOptions) -> dict[str, Any]:
    """One channel of metrics.json."""
    entry: dict[str, Any] = {
        "name": ch.name,
        "source": ch.source,
        "source_units": ch.source_units,
        "units": "m/s^2",
        "rate_in_hz": ch.rate_in,
        "rate_hz": ch.rate,
        "samples": int(ch.x.size),
        "duration_s": ch.x.size / ch.rate,
        "rms": ch.stats.rms,
        "peak": ch.stats.peak,
        "crest_factor": ch.stats.crest_factor,
        "kurtosis": ch.stats.kurtosis,
        "welch_resolution_hz": ch.welch.resolution,
        "welch_peaks": _peaks(ch.welch_peaks),
        "envelope_resolution_hz": ch.envelope.resolution,
        "envelope_band_hz": list(options.envelope_band) if options.envelope_band else None,
        "envelope_peaks": _peaks(ch.envelope_peaks),
        "ball_passage": None,
    }
    if ch.passage is not None:
        entry["ball_passage"] = {
            "predicted_hz": ch.passage.predicted_hz,
            "measured_hz": ch.passage.measured_hz,
            "amplitude": ch.passage.amplitude,
            "error_percent": ch.passage.error_percent,
            "search_window_percent": 100.0 * options.passage_window,
        }
    return entry


#: below this Pearson correlation after alignment the two records are not the same motion
LOW_CORRELATION = 0.3
#: a lag in the outer tenth of the search window is "at its edge": the peak the correlation
#: climbs towards lies outside (noise moves the maximum a few samples in from the edge)
EDGE_SHARE = 0.9


def alignment_warnings(c: Comparison, max_lag: float | None) -> list[str]:
    """Why the lag found may be no alignment at all: it sits at the edge of the search window
    (the best match lies outside it, or there is none), or the aligned records hardly
    correlate; each text says what to do."""
    out = []
    lag = c.alignment.lag
    if max_lag is not None and abs(lag) >= EDGE_SHARE * max_lag:
        out.append(
            f"the lag {lag * 1e3:+.3f} ms is at the edge of the ±{max_lag * 1e3:g} ms "
            "search window: the records' clocks differ by more, or they do not match; "
            "check that both were recorded at the same time on one clock (their stamps), "
            "or widen the search with --max-lag"
        )
    if not c.correlation >= LOW_CORRELATION:  # NaN too
        out.append(
            f"correlation after alignment {c.correlation:.4f} < {LOW_CORRELATION:g}: the "
            "records do not show the same motion; the NRMSE and lag mean little (same run "
            "and channel? a --bandpass around the shared content may help)"
        )
    return out


def overlap_s(c: Comparison, rate: float) -> float:
    """How long the aligned records overlap [s] (``rate``: the common analysis rate [Hz])."""
    return c.alignment.reference.size / rate


def comparison_entry(c: Comparison, rate: float) -> dict[str, Any]:
    """The comparison block of metrics.json (``rate``: the common analysis rate [Hz])."""
    return {
        "lag_s": c.alignment.lag,
        "lag_samples": c.alignment.lag_samples,
        "overlap_s": overlap_s(c, rate),
        "nrmse": c.nrmse,
        "correlation": c.correlation,
        "spectral_distance_db": c.spectral_distance_db,
        "distance_band_hz": list(c.distance_band),
    }


@dataclass(frozen=True)
class FrfPeak:
    """The main peak of |H1| (in a band) and the coherence there and on average."""

    units: str  # of |H1|: "m/s^2 per N"
    peak_hz: float
    peak_magnitude: float
    coherence_at_peak: float
    mean_coherence: float
    band: tuple[float, float] | None  # searched [Hz]; None: all lines


def frf_peak(
    frf: signals.FrequencyResponse, band: tuple[float, float] | None, excitation_units: str
) -> FrfPeak:
    """The main peak of |H1| (in a band) and the coherence there and on average."""
    sel = (
        np.ones(frf.f.size, dtype=bool) if band is None else (frf.f >= band[0]) & (frf.f <= band[1])
    )
    sel[0] = False
    if not np.any(sel):
        raise AnalysisError("the FRF band holds no spectral line")
    idx = np.flatnonzero(sel)
    i = int(idx[np.argmax(np.abs(frf.h[idx]))])
    return FrfPeak(
        units=f"m/s^2 per {excitation_units}",
        peak_hz=float(frf.f[i]),
        peak_magnitude=float(np.abs(frf.h[i])),
        coherence_at_peak=float(frf.coherence[i]),
        mean_coherence=float(np.mean(frf.coherence[idx])),
        band=band,
    )


def frf_entry(peak: FrfPeak) -> dict[str, Any]:
    """An FRF block of metrics.json (and of twin.json)."""
    return {
        "units": peak.units,
        "peak_hz": peak.peak_hz,
        "peak_magnitude": peak.peak_magnitude,
        "coherence_at_peak": peak.coherence_at_peak,
        "mean_coherence": peak.mean_coherence,
        "band_hz": list(peak.band) if peak.band else None,
    }


@dataclass(frozen=True)
class AlignedComparison:
    """Measured against simulated, and how the two were put on one time base."""

    comparison: Comparison
    aligned_by: str  # timestamps+xcorr (two bags) | xcorr
    start_offset: float | None  # bags: simulated first stamp − measured first stamp [s]
    lag_window: float | None  # the ± lag search window [s]; None: the whole record
    warnings: list[str]  # why the alignment may not be one (empty: trustworthy)


@dataclass(frozen=True)
class CompareResult:
    """A finished comparison (what ``ballscrew-compare`` found), and the folder of its files."""

    rate: float  # the common analysis rate [Hz]
    offset: str  # offset removal mode
    bandpass: tuple[float, float] | None  # applied to both records first [Hz]
    feed_velocity: float | None  # [m/s]
    prediction: Prediction | None
    options: AnalysisOptions
    channels: list[ChannelAnalysis]  # measured, then sim (with a simulated run)
    comparison: AlignedComparison | None  # with a simulated run
    frf: FrfPeak | None  # with a known excitation
    lines: CharacteristicLines | None  # a screw with a speed
    orders: orders.OrderResult | None  # with --orders
    out: Path

    @property
    def report_path(self) -> Path:
        return self.out / "report.md"


def compare_entry(result: CompareResult) -> dict[str, Any]:
    """The content of metrics.json: the JSON form of the result, made only where it is written
    (the layout in this module's docstring)."""
    pred, options, c = result.prediction, result.options, result.comparison
    entry: dict[str, Any] = {
        "schema": SCHEMA,
        "units": "m/s^2",
        "rate_hz": result.rate,
        "offset": result.offset,
        "bandpass_hz": list(result.bandpass) if result.bandpass else None,
        "feed_mm_min": result.feed_velocity / MM_PER_MIN
        if result.feed_velocity is not None
        else None,
        "prediction": None
        if pred is None
        else {
            "ball_passage_hz": pred.ball_passage_hz,
            "source": pred.source,
            "harmonics_hz": [k * pred.ball_passage_hz for k in range(1, options.harmonics + 1)],
        },
        "channels": {ch.role: channel_entry(ch, options) for ch in result.channels},
        "comparison": None
        if c is None
        else {
            **comparison_entry(c.comparison, result.rate),
            "aligned_by": c.aligned_by,
            "start_offset_s": c.start_offset,
            "lag_window_s": c.lag_window,
            "alignment_warnings": c.warnings,
        },
        "frf": frf_entry(result.frf) if result.frf is not None else None,
        "characteristic_lines": characteristic_entry(result.lines)
        if result.lines is not None
        else None,
    }
    if result.orders is not None:
        entry["orders"] = orders.orders_entry(result.orders)
    return entry


def _json_safe(value: Any) -> Any:
    """NaN and infinities become null (strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    return value


def write_metrics(path: Path, metrics: dict[str, Any]) -> None:
    path.write_text(json.dumps(_json_safe(metrics), indent=2, allow_nan=False) + "\n")
