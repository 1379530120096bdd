# SPDX-License-Identifier: Apache-2.0
"""Signals and metrics on synthetic records with known content (tones, impact trains, known
lags, known filters, noise); each test states its tolerance."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from ballscrew_ros.analysis import metrics, signals
from ballscrew_ros.analysis.loaders import load_signal
from ballscrew_ros.analysis.signals import AnalysisError

MFPT = (
    Path(__file__).resolve().parents[2]
    / ".."
    / "shared"
    / "data"
    / "mfpt-inner-race"
    / "InnerRaceFault_vload_1.mat"
)
MFPT_BEARING = "balls=8,ball_mm=5.969,pitch_mm=31.623,angle_deg=0,shaft_hz=25"
RATE = 10_000.0
RNG = np.random.default_rng(42)


def impact_train(
    rate: float,
    duration: float,
    repetition_hz: float,
    carrier_hz: float,
    zeta: float = 0.03,
    noise: float = 0.0,
    jitter: float = 0.0,
) -> np.ndarray:
    """Decaying bursts of a resonance, one per period of repetition_hz: what ball passages
    through a load zone excite."""
    n = int(rate * duration)
    x = np.zeros(n)
    omega = 2 * math.pi * carrier_hz
    burst_t = np.arange(int(0.2 * rate / carrier_hz / zeta)) / rate
    burst = np.exp(-zeta * omega * burst_t) * np.sin(omega * burst_t)
    for k in range(int(duration * repetition_hz)):
        i = int(round((k / repetition_hz + RNG.normal(0, jitter)) * rate))
        if 0 <= i < n:
            seg = burst[: n - i]
            x[i : i + seg.size] += seg
    return x + RNG.normal(0, noise, n)


def test_amplitude_spectrum_of_an_off_bin_tone() -> None:
    """A 123.37 Hz tone of amplitude 2.5 at 1 Hz bins: frequency within 0.05 bin, height 3 %
    (Hann window, log-parabola interpolation)."""
    t = np.arange(int(4 * RATE)) / RATE
    spec = signals.amplitude_spectrum(2.5 * np.sin(2 * math.pi * 123.37 * t), RATE, 1.0)
    peak = signals.spectral_peaks(spec, 1)[0]
    assert peak.hz == pytest.approx(123.37, abs=0.05 * spec.resolution)
    assert peak.amplitude == pytest.approx(2.5, rel=0.03)


def test_peaks_strongest_first() -> None:
    t = np.arange(int(2 * RATE)) / RATE
    x = (
        np.sin(2 * math.pi * 300 * t)
        + 3 * np.sin(2 * math.pi * 1200 * t)
        + 2 * np.sin(2 * math.pi * 50 * t)
        + RNG.normal(0, 0.01, t.size)
    )
    peaks = signals.spectral_peaks(signals.amplitude_spectrum(x, RATE, 2.0), 3)
    assert [round(p.hz) for p in peaks] == [1200, 50, 300]
    assert peaks[0].amplitude > peaks[1].amplitude > peaks[2].amplitude


def test_envelope_finds_the_impact_rate_the_raw_spectrum_hides() -> None:
    """Impacts at 37.3 Hz ringing a 2.2 kHz resonance, noise at 30 % of the RMS: the envelope
    line is within 0.2 % of 37.3 Hz; the raw spectrum's top peak is the resonance."""
    x = impact_train(RATE, 8.0, 37.3, 2200.0)
    x = x + RNG.normal(0, 0.3 * np.std(x), x.size)
    raw = signals.spectral_peaks(signals.amplitude_spectrum(x, RATE, 1.0), 1)[0]
    assert abs(raw.hz - 2200) < 100
    env = signals.envelope_spectrum(x, RATE, 0.25, band=(1500, 3000))
    top = signals.spectral_peaks(env, 1)[0]
    assert top.hz == pytest.approx(37.3, rel=2e-3)
    match = metrics.passage_match(env, 37.5, 0.05)
    assert match.error_percent == pytest.approx(100 * (match.measured_hz / 37.5 - 1))
    assert match.measured_hz == pytest.approx(37.3, rel=2e-3)


def test_waveform_statistics() -> None:
    t = np.arange(100_000) / RATE
    s = signals.waveform_stats(2 * np.sin(2 * math.pi * 50 * t))
    assert s.rms == pytest.approx(2 / math.sqrt(2), rel=1e-4)
    assert s.crest_factor == pytest.approx(math.sqrt(2), rel=1e-3)
    assert s.kurtosis == pytest.approx(1.5, rel=1e-3)
    g = signals.waveform_stats(RNG.normal(0, 1, 200_000))
    assert g.kurtosis == pytest.approx(3.0, abs=0.05)


def test_alignment_recovers_a_known_lag_and_noise_level() -> None:
    """A record delayed by 123 samples with noise of 20 % RMS: lag exact, NRMSE 0.20 ± 0.02."""
    base = impact_train(RATE, 2.0, 25.0, 800.0) + 0.2 * RNG.normal(0, 1, int(2 * RATE))
    lag = 123
    measured = np.concatenate([np.zeros(lag), base])[: base.size]
    measured = measured + RNG.normal(0, 0.2 * np.std(base), base.size)
    al = signals.align(measured, base, RATE, max_lag=0.1)
    assert al.lag_samples == lag
    assert al.lag == pytest.approx(lag / RATE)
    assert signals.nrmse(al.reference, al.other) == pytest.approx(0.2, abs=0.02)
    assert signals.correlation(al.reference, al.other) > 0.97
    with pytest.raises(AnalysisError, match="no correlation"):
        signals.align(np.ones(100), np.ones(100), RATE)


def test_resampling_keeps_the_band_and_rejects_aliases() -> None:
    """48 kHz → 1 kHz: a 100 Hz tone keeps its amplitude (1 %); a 3 kHz tone, which would alias
    to 0 Hz, is attenuated by more than 60 dB."""
    fs = 48_000.0
    t = np.arange(int(2 * fs)) / fs
    y = signals.resample(np.sin(2 * math.pi * 100 * t), fs, 1000.0)
    assert y.size == 2000
    assert np.std(y[200:-200]) * math.sqrt(2) == pytest.approx(1.0, rel=0.01)
    alias = signals.resample(np.sin(2 * math.pi * 3000 * t), fs, 1000.0)
    assert np.std(alias[200:-200]) < 1e-3


def test_offsets_and_bandpass() -> None:
    t = np.arange(int(RATE)) / RATE
    x = 9.80665 + np.sin(2 * math.pi * 10 * t)
    assert abs(np.mean(signals.remove_offset(x, "gravity"))) < 1e-3
    assert abs(np.mean(signals.remove_offset(x + 3, "mean"))) < 1e-12
    y = signals.bandpass(
        np.sin(2 * math.pi * 10 * t) + np.sin(2 * math.pi * 1000 * t), RATE, (500, 2000)
    )
    assert np.std(y[1000:-1000]) * math.sqrt(2) == pytest.approx(1.0, rel=0.02)
    with pytest.raises(AnalysisError, match="Nyquist"):
        signals.bandpass(x, RATE, (100, 6000))
    with pytest.raises(AnalysisError, match="LOW:HIGH"):
        signals.parse_band("100-200")


def test_spectral_distance() -> None:
    f = np.linspace(0, 100, 101)
    p = 1 + f
    assert signals.spectral_distance_db(f, p, p, (10, 50)) == pytest.approx(0.0)
    assert signals.spectral_distance_db(f, p, 4 * p, (10, 50)) == pytest.approx(10 * math.log10(4))


def test_frf_h1_of_a_known_filter() -> None:
    """White-noise excitation through a resonant IIR filter: |H1| within 3 % of the filter's
    response around its peak, coherence > 0.98; output noise lowers the coherence where the
    response is weak (off the peak)."""
    x = RNG.normal(0, 1, int(20 * RATE))
    b, a = scipy.signal.iirpeak(1000.0, 20.0, fs=RATE)
    y = scipy.signal.lfilter(b, a, x)
    frf = signals.frf_h1(x, y, RATE, 5.0)
    _, h_true = scipy.signal.freqz(b, a, worN=frf.f, fs=RATE)
    near = (frf.f > 900) & (frf.f < 1100)
    np.testing.assert_allclose(np.abs(frf.h[near]), np.abs(h_true[near]), rtol=0.03)
    assert np.min(frf.coherence[near]) > 0.98
    off_peak = (frf.f > 2000) & (frf.f < 4000)
    assert np.min(frf.coherence[off_peak]) > 0.98
    noisy = signals.frf_h1(x, y + RNG.normal(0, np.std(y), y.size), RATE, 5.0)
    assert np.mean(noisy.coherence[off_peak]) < 0.5
    assert metrics.frf_peak(frf, (500, 1500), "N").peak_hz == pytest.approx(1000, abs=5)


def test_too_short_for_the_resolution() -> None:
    with pytest.raises(AnalysisError, match="too short for a resolution of 0.1 Hz"):
        signals.amplitude_spectrum(np.ones(1000), RATE, 0.1)


def test_ball_screw_prediction_matches_the_paper(params) -> None:
    """200 mm/min → 1.6967 Hz in the paper (±0.5 %); the slip factor scales it."""
    feed = 200e-3 / 60
    pred = metrics.screw_prediction(params, feed)
    assert pred.ball_passage_hz == pytest.approx(1.6967, rel=5e-3)
    slipping = metrics.screw_prediction(params.replace({"contact.slip_factor": 0.98}), feed)
    assert slipping.ball_passage_hz == pytest.approx(0.98 * pred.ball_passage_hz, rel=1e-12)


def test_bearing_prediction() -> None:
    geo = metrics.parse_bearing(MFPT_BEARING)
    assert metrics.bearing_prediction(geo).ball_passage_hz == pytest.approx(118.875, abs=0.01)
    assert geo.passage_hz("outer") == pytest.approx(81.125, abs=0.01)
    with pytest.raises(AnalysisError, match="missing shaft_hz"):
        metrics.parse_bearing("balls=8,ball_mm=5.969,pitch_mm=31.623,angle_deg=0")


@pytest.mark.parametrize(
    "change, message",
    [
        ("angle_deg=nan", "--bearing angle_deg: nan is not finite"),
        ("shaft_hz=inf", "--bearing shaft_hz: inf is not finite"),
        ("balls=8.7", "--bearing balls: expected a whole number, got 8.7"),
        ("balls=1e400", "--bearing balls: inf is not finite"),
    ],
)
def test_a_bearing_value_not_finite_or_balls_not_whole_is_refused(
    change: str, message: str
) -> None:
    # NaN lines (null in metrics.json) with exit 0, 8.7 balls run as 8, an OverflowError
    key = change.partition("=")[0]
    text = ",".join(
        change if item.startswith(f"{key}=") else item for item in MFPT_BEARING.split(",")
    )
    with pytest.raises(AnalysisError, match=re.escape(message)):
        metrics.parse_bearing(text)


def test_channel_and_comparison_entries_have_the_schema() -> None:
    options = metrics.AnalysisOptions(resolution=1.0, n_peaks=5)
    x = impact_train(RATE, 3.0, 40.0, 1500.0, noise=0.01)
    pred = metrics.Prediction(40.0, "test", None)
    ch = metrics.analyse_channel(
        "measured",
        x,
        RATE,
        name="a",
        source="f.csv",
        source_units="g",
        rate_in=RATE,
        options=options,
        prediction=pred,
    )
    entry = metrics.channel_entry(ch, options)
    for key in (
        "rms",
        "peak",
        "crest_factor",
        "kurtosis",
        "welch_peaks",
        "envelope_peaks",
        "ball_passage",
    ):
        assert key in entry
    assert len(entry["welch_peaks"]) == 5
    amps = [p["amplitude"] for p in entry["envelope_peaks"]]
    assert amps == sorted(amps, reverse=True)
    assert set(entry["envelope_peaks"][0]) == {"hz", "amplitude"}
    assert abs(entry["ball_passage"]["error_percent"]) < 0.5
    sim = metrics.analyse_channel(
        "sim",
        np.roll(x, 50),
        RATE,
        name="b",
        source="s",
        source_units="m/s2",
        rate_in=RATE,
        options=options,
        prediction=pred,
    )
    comp = metrics.comparison_entry(metrics.compare_channels(ch, sim, options, 0.1), RATE)
    assert comp["lag_samples"] == -50
    assert comp["correlation"] > 0.99


@pytest.mark.skipif(
    not MFPT.exists(), reason="the MFPT record (../shared next to the repo) is not on this machine"
)
def test_mfpt_inner_race_line_is_just_below_the_prediction() -> None:
    """SOURCE.md: the passage line sits about 1 % below 118.9 Hz (ball slip); accept
    −1.5 … −0.3 %."""
    sig = load_signal(MFPT, "bearing.gs", rate_field="bearing.sr", units="g")
    env = signals.envelope_spectrum(signals.remove_offset(sig.values), sig.rate, 0.5)
    pred = metrics.bearing_prediction(metrics.parse_bearing(MFPT_BEARING))
    match = metrics.passage_match(env, pred.ball_passage_hz, 0.05)
    assert -1.5 < match.error_percent < -0.3
