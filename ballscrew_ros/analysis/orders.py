# SPDX-License-Identifier: Apache-2.0
"""Computed order tracking: a record resampled at equal shaft-angle increments, and its spectrum
in orders of the shaft's rotation.

At a varying speed a line whose frequency is proportional to the speed (the ball passage, a
gear mesh) smears over a band in Hz; against the shaft angle it stays one line, at its order
(cycles per revolution). The angle comes from the motion: for the ball screw θ = 2π·travel/P_h,
so the screw turns once per lead of worktable travel. Pure functions on numpy arrays (SI units).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ballscrew_ros.analysis import signals
from ballscrew_ros.analysis.signals import AnalysisError, Peak, Spectrum
from ballscrew_ros.model.build import build_model
from ballscrew_ros.params import ModelParams

#: fewest whole revolutions an order spectrum is computed from
MIN_REVOLUTIONS = 4.0


@dataclass(frozen=True)
class AngleRecord:
    """A record at equal angle steps: ``x[k]`` at the angle k/samples_per_rev revolutions."""

    x: np.ndarray
    samples_per_rev: float
    revolutions: float


@dataclass(frozen=True)
class OrderSpectrum:
    """Amplitude spectrum over orders [cycles per revolution]; a line A sin(2π·o·θ/2π) shows
    with height ≈ A at order o."""

    order: np.ndarray
    amplitude: np.ndarray
    resolution: float  # bin width [orders]
    revolutions: float  # revolutions of the record


@dataclass(frozen=True)
class OrderMatch:
    """The strongest order line near a predicted order."""

    predicted_order: float
    order: float | None
    amplitude: float | None
    error_percent: float | None


def screw_angle(times: np.ndarray, feed_velocity: np.ndarray, lead: float) -> np.ndarray:
    """Screw angle [rad] turned since the first sample, θ = 2π ∫|v| dt / P_h (trapezoidal; the
    absolute feed, so the angle keeps growing through a reversal)."""
    speed = np.abs(np.asarray(feed_velocity, dtype=float))
    steps = 0.5 * (speed[1:] + speed[:-1]) * np.diff(times)
    return 2.0 * math.pi / lead * np.concatenate([[0.0], np.cumsum(steps)])


def angle_resample(x: np.ndarray, angle: np.ndarray, samples_per_rev: float) -> AngleRecord:
    """x (sampled in time, at the angles ``angle`` [rad], non-decreasing) interpolated at equal
    angle steps. The time record must already be band-limited below what the slowest speed
    samples: the interpolation does no anti-aliasing of its own."""
    if x.size != angle.size or x.size < 2:
        raise AnalysisError("order tracking needs a record and an angle of equal length ≥ 2")
    if np.any(np.diff(angle) < 0) or not np.all(np.isfinite(angle)):
        raise AnalysisError("the shaft angle must not decrease (use the absolute speed)")
    revolutions = float(angle[-1] - angle[0]) / (2.0 * math.pi)
    if revolutions < MIN_REVOLUTIONS:
        raise AnalysisError(
            f"the record covers {revolutions:.3g} shaft revolutions; order "
            f"tracking needs at least {MIN_REVOLUTIONS:g}"
        )
    n = int(math.floor(revolutions * samples_per_rev)) + 1
    grid = angle[0] + 2.0 * math.pi * np.arange(n) / samples_per_rev
    # where the shaft stands still the angle repeats: keep the first sample of each angle
    keep = np.concatenate([[True], np.diff(angle) > 0])
    return AngleRecord(np.interp(grid, angle[keep], x[keep]), samples_per_rev, revolutions)


def order_spectrum(record: AngleRecord, resolution: float) -> OrderSpectrum:
    """Welch amplitude spectrum of an angle record, bins ``resolution`` orders wide."""
    spec = signals.amplitude_spectrum(record.x, record.samples_per_rev, resolution, signals.ANGLE)
    return OrderSpectrum(
        order=spec.f,
        amplitude=spec.amplitude,
        resolution=spec.resolution,
        revolutions=record.revolutions,
    )


def _as_spectrum(spec: OrderSpectrum) -> Spectrum:
    return Spectrum(f=spec.order, amplitude=spec.amplitude, resolution=spec.resolution)


def order_peaks(
    spec: OrderSpectrum, n: int, lo: float | None = None, hi: float | None = None
) -> list[Peak]:
    """The n strongest order lines (``Peak.hz`` holds the order), strongest first."""
    return signals.spectral_peaks(_as_spectrum(spec), n, lo, hi)


def order_match(spec: OrderSpectrum, predicted: float, window: float) -> OrderMatch:
    """The strongest line within ± window·predicted of the predicted order."""
    peak = signals.strongest_peak_in(
        _as_spectrum(spec), predicted * (1 - window), predicted * (1 + window)
    )
    if peak is None:
        return OrderMatch(predicted, None, None, None)
    return OrderMatch(predicted, peak.hz, peak.amplitude, 100.0 * (peak.hz - predicted) / predicted)


def screw_passage_order(params: ModelParams) -> float:
    """Ball passages per screw revolution, f_bp / f_screw with f_screw = v/P_h (MODEL.md §3):
    the same at every speed."""
    model = build_model(params)
    v = 1.0  # any nonzero feed: the ratio is speed-independent
    return model.ball_passage_hz(v) * params.geometry.lead / v


@dataclass(frozen=True)
class OrderAnalysis:
    """One channel's order spectra and the passage line found in its envelope."""

    spectrum: OrderSpectrum
    envelope: OrderSpectrum
    peaks: list[Peak]  # Peak.hz: order
    envelope_peaks: list[Peak]
    passage: OrderMatch | None


def analyse_orders(
    x: np.ndarray,
    angle: np.ndarray,
    rate: float,
    *,
    resolution: float,
    samples_per_rev: float,
    n_peaks: int,
    predicted: float | None,
    window: float,
    envelope_band: tuple[float, float] | None = None,
) -> OrderAnalysis:
    """Order spectrum of a time record x (at ``rate``) sampled at the shaft angles ``angle``
    [rad], and the order spectrum of its envelope. The envelope is taken in time, at the full
    rate (band-passed around ``envelope_band`` [Hz] first when given), and then resampled by
    angle: the carrier may lie far above what the angle grid samples."""
    spec = order_spectrum(angle_resample(x, angle, samples_per_rev), resolution)
    carrier = signals.bandpass(x, rate, envelope_band) if envelope_band else x - np.mean(x)
    env_time = signals.envelope(carrier)
    env_record = angle_resample(env_time - np.mean(env_time), angle, samples_per_rev)
    env = order_spectrum(env_record, resolution)
    return OrderAnalysis(
        spectrum=spec,
        envelope=env,
        peaks=order_peaks(spec, n_peaks),
        envelope_peaks=order_peaks(env, n_peaks),
        passage=order_match(env, predicted, window) if predicted is not None else None,
    )


def samples_per_rev_for(rate: float, shaft_hz_max: float) -> float:
    """Angle samples per revolution that keep the time record's rate at the highest speed."""
    if not shaft_hz_max > 0:
        raise AnalysisError("order tracking needs a shaft speed above zero")
    return float(max(8, int(math.ceil(rate / shaft_hz_max))))


def order_entry(analysis: OrderAnalysis) -> dict[str, Any]:
    """One channel's block of metrics.json (``orders``)."""
    m = analysis.passage
    return {
        "resolution_orders": analysis.spectrum.resolution,
        "revolutions": analysis.spectrum.revolutions,
        "order_peaks": [{"order": p.hz, "amplitude": p.amplitude} for p in analysis.peaks],
        "envelope_order_peaks": [
            {"order": p.hz, "amplitude": p.amplitude} for p in analysis.envelope_peaks
        ],
        "ball_passage": None
        if m is None
        else {
            "predicted_order": m.predicted_order,
            "order": m.order,
            "amplitude": m.amplitude,
            "error_percent": m.error_percent,
        },
    }


@dataclass(frozen=True)
class OrderResult:
    """The order analysis of a comparison's channels at one shaft speed."""

    speed_source: str  # what the shaft speed was taken from
    shaft_hz_mean: float  # [rev/s]; NaN: not one speed to tell
    predicted: float  # the ball-passage order
    harmonics: int  # predicted orders listed: 1×, 2×, … [count]
    channels: dict[str, OrderAnalysis]  # by role


def orders_entry(block: OrderResult) -> dict[str, Any]:
    """The orders block of metrics.json."""
    return {
        "speed_source": block.speed_source,
        "shaft_hz_mean": block.shaft_hz_mean,
        "predicted_ball_passage_order": block.predicted,
        "harmonics_orders": [k * block.predicted for k in range(1, block.harmonics + 1)],
        "channels": {role: order_entry(a) for role, a in block.channels.items()},
    }
