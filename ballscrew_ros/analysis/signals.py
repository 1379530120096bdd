# SPDX-License-Identifier: Apache-2.0
"""Signal processing for acceleration records: resampling, offsets, filters, spectra, envelope,
alignment and the distances between two records. Pure functions on numpy arrays (SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import scipy.signal
import scipy.stats

from ballscrew_ros.analysis.loaders import G0
from ballscrew_ros.errors import BallscrewError

#: how closely a resampling ratio is approximated by up/down integers
RESAMPLE_MAX_DENOMINATOR = 50000
#: Butterworth band-pass order (applied forward and backward, so twice this in effect)
BANDPASS_ORDER = 4
#: listed peaks are at least this many bins apart (the higher one is kept)
PEAK_SEPARATION_BINS = 5


class AnalysisError(BallscrewError, ValueError):
    """The data cannot give what was asked (too short, bad band, nothing to align)."""


@dataclass(frozen=True)
class Domain:
    """What a record is sampled over, for the messages: its bin unit, its length's unit and the
    option that sets the bin width."""

    bin_unit: str
    span_unit: str
    option: str


TIME = Domain("Hz", "s", "--resolution")
ANGLE = Domain("orders", "revolutions", "--order-resolution")


@dataclass(frozen=True)
class Peak:
    hz: float
    amplitude: float


@dataclass(frozen=True)
class Spectrum:
    """A one-sided amplitude spectrum: a sinusoid A sin(2πft) shows as a peak of height ≈ A."""

    f: np.ndarray  # [Hz]
    amplitude: np.ndarray  # [unit of the signal]
    resolution: float  # bin width [Hz]


def resample(x: np.ndarray, rate: float, new_rate: float) -> np.ndarray:
    """Resample with a polyphase anti-aliasing filter (scipy.signal.resample_poly)."""
    if new_rate <= 0:
        raise AnalysisError(f"target rate {new_rate:g} Hz must be positive")
    if math.isclose(rate, new_rate, rel_tol=1e-9):
        return np.asarray(x, dtype=float)
    ratio = Fraction(new_rate / rate).limit_denominator(RESAMPLE_MAX_DENOMINATOR)
    if ratio.numerator == 0:
        raise AnalysisError(f"cannot resample {rate:g} Hz to {new_rate:g} Hz")
    resampled: np.ndarray = scipy.signal.resample_poly(
        np.asarray(x, dtype=float), ratio.numerator, ratio.denominator
    )
    return resampled


def resampled_rate(rate: float, new_rate: float) -> float:
    """The rate :func:`resample` really produces (the up/down ratio is rational)."""
    if math.isclose(rate, new_rate, rel_tol=1e-9):
        return rate
    return rate * float(Fraction(new_rate / rate).limit_denominator(RESAMPLE_MAX_DENOMINATOR))


#: offset removal: mean (DC; a piezo sensor has none), linear (drift), gravity (subtract 1 g,
#: for a DC-coupled sensor along the vertical), none
OFFSET_MODES = ("mean", "linear", "gravity", "none")


def remove_offset(x: np.ndarray, mode: str = "mean") -> np.ndarray:
    """Remove the DC part (``mean``), a linear drift, or exactly 1 g (``gravity``)."""
    if mode == "mean":
        centred: np.ndarray = x - np.mean(x)
        return centred
    if mode == "linear":
        detrended: np.ndarray = scipy.signal.detrend(x, type="linear")
        return detrended
    if mode == "gravity":
        without_g: np.ndarray = x - G0
        return without_g
    if mode == "none":
        return x
    raise AnalysisError(f"offset mode {mode!r}: expected one of {', '.join(OFFSET_MODES)}")


def check_band(band: tuple[float, float], rate: float, what: str = "band") -> None:
    lo, hi = band
    if not (0 <= lo < hi):
        raise AnalysisError(f"{what} {lo:g}:{hi:g} Hz: expected 0 ≤ low < high")
    if hi > rate / 2:
        raise AnalysisError(
            f"{what} {lo:g}:{hi:g} Hz reaches above the Nyquist frequency {rate / 2:g} Hz"
        )


def bandpass(x: np.ndarray, rate: float, band: tuple[float, float]) -> np.ndarray:
    """Zero-phase Butterworth band-pass (low edge 0: low-pass; high edge at Nyquist: high-pass)."""
    check_band(band, rate, "band-pass")
    lo, hi = band
    nyq = rate / 2
    if lo <= 0 and hi >= nyq:
        return x
    if lo <= 0:
        sos = scipy.signal.butter(BANDPASS_ORDER, hi, "lowpass", fs=rate, output="sos")
    elif hi >= nyq:
        sos = scipy.signal.butter(BANDPASS_ORDER, lo, "highpass", fs=rate, output="sos")
    else:
        sos = scipy.signal.butter(BANDPASS_ORDER, (lo, hi), "bandpass", fs=rate, output="sos")
    filtered: np.ndarray = scipy.signal.sosfiltfilt(sos, x)
    return filtered


def segment_length(n: int, rate: float, resolution: float, domain: Domain = TIME) -> int:
    """Welch segment for a bin width ``resolution``; a record shorter than one segment is an
    error (one sample short, as a record of exactly 1/resolution is, takes the whole record)."""
    if not (resolution > 0 and math.isfinite(resolution)):
        raise AnalysisError(f"resolution {resolution!r} {domain.bin_unit} must be positive")
    nperseg = int(math.ceil(rate / resolution))
    if nperseg == n + 1:
        nperseg = n
    if nperseg > n:
        raise AnalysisError(
            f"record of {n / rate:.4g} {domain.span_unit} is too short for a resolution of "
            f"{resolution:g} {domain.bin_unit} (needs at least {1 / resolution:.4g} "
            f"{domain.span_unit}); ask for a coarser {domain.option}"
        )
    return nperseg


def amplitude_spectrum(
    x: np.ndarray, rate: float, resolution: float, domain: Domain = TIME
) -> Spectrum:
    """Welch (Hann, 50 % overlap) power spectrum as peak amplitude √(2 P)."""
    nperseg = segment_length(x.size, rate, resolution, domain)
    f, p = scipy.signal.welch(
        x, fs=rate, window="hann", nperseg=nperseg, scaling="spectrum", detrend="constant"
    )
    return Spectrum(f=f, amplitude=np.sqrt(2.0 * p), resolution=rate / nperseg)


def power_spectral_density(
    x: np.ndarray, rate: float, resolution: float
) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD [unit²/Hz] (Hann, 50 % overlap)."""
    nperseg = segment_length(x.size, rate, resolution)
    f, psd = scipy.signal.welch(x, fs=rate, window="hann", nperseg=nperseg, detrend="constant")
    return f, psd


def envelope(x: np.ndarray) -> np.ndarray:
    """|x + i H[x]|: the Hilbert envelope."""
    env: np.ndarray = np.abs(scipy.signal.hilbert(x))
    return env


def envelope_spectrum(
    x: np.ndarray, rate: float, resolution: float, band: tuple[float, float] | None = None
) -> Spectrum:
    """Amplitude spectrum of the Hilbert envelope of x (band-passed first when a band is given):
    repeated impacts show at their repetition rate even where resonances dominate the raw
    spectrum."""
    carrier = bandpass(x, rate, band) if band is not None else x - np.mean(x)
    env = envelope(carrier)
    return amplitude_spectrum(env - np.mean(env), rate, resolution)


def spectral_peaks(
    spec: Spectrum, n: int, fmin: float | None = None, fmax: float | None = None
) -> list[Peak]:
    """The n highest local maxima in [fmin, fmax] (default: above two bins), at least
    PEAK_SEPARATION_BINS apart, strongest first;
    frequency and height refined by a parabola through the log amplitudes of three bins."""
    lo = 2 * spec.resolution if fmin is None else fmin
    hi = spec.f[-1] if fmax is None else fmax
    amp = spec.amplitude
    index, _ = scipy.signal.find_peaks(amp, distance=PEAK_SEPARATION_BINS)
    index = index[(spec.f[index] >= lo) & (spec.f[index] <= hi)]
    index = index[np.argsort(amp[index])[::-1][:n]]
    peaks = [refine_peak(spec, int(i)) for i in index]
    return sorted(peaks, key=lambda p: p.amplitude, reverse=True)


def refine_peak(spec: Spectrum, i: int) -> Peak:
    """Peak at bin i, interpolated with a parabola through ln|A| of bins i−1, i, i+1."""
    amp = spec.amplitude
    if i <= 0 or i >= amp.size - 1 or min(amp[i - 1 : i + 2]) <= 0:
        return Peak(float(spec.f[i]), float(amp[i]))
    a, b, c = np.log(amp[i - 1 : i + 2])
    denom = a - 2 * b + c
    shift = 0.5 * (a - c) / denom if denom < 0 else 0.0
    height = math.exp(b - 0.25 * (a - c) * shift)
    return Peak(float(spec.f[i] + shift * spec.resolution), float(height))


def strongest_peak_in(spec: Spectrum, lo: float, hi: float) -> Peak | None:
    """The highest local maximum with lo ≤ f ≤ hi, or None."""
    peaks = spectral_peaks(spec, 1, lo, hi)
    return peaks[0] if peaks else None


@dataclass(frozen=True)
class WaveformStats:
    rms: float
    peak: float  # max |x|
    crest_factor: float  # peak / rms
    kurtosis: float  # Pearson's (3 for a Gaussian)


def waveform_stats(x: np.ndarray) -> WaveformStats:
    rms = float(np.sqrt(np.mean(x**2)))
    peak = float(np.max(np.abs(x)))
    kurt = float(scipy.stats.kurtosis(x, fisher=False)) if np.ptp(x) > 0 else float("nan")
    return WaveformStats(
        rms=rms, peak=peak, crest_factor=peak / rms if rms > 0 else float("nan"), kurtosis=kurt
    )


@dataclass(frozen=True)
class Alignment:
    """``other`` delayed by ``lag`` seconds matches ``reference``: ref[n] ≈ other[n − lag·rate]."""

    lag_samples: int
    lag: float  # [s]
    peak_correlation: float
    reference: np.ndarray  # the overlapping parts, same length
    other: np.ndarray


def align(
    reference: np.ndarray, other: np.ndarray, rate: float, max_lag: float | None = None
) -> Alignment:
    """Time alignment by the maximum of the cross-correlation (within ±max_lag seconds)."""
    a = reference - np.mean(reference)
    b = other - np.mean(other)
    corr = scipy.signal.correlate(a, b, mode="full", method="fft")
    lags = scipy.signal.correlation_lags(a.size, b.size, mode="full")
    if max_lag is not None:
        keep = np.abs(lags) <= max_lag * rate
        corr, lags = corr[keep], lags[keep]
    if corr.size == 0 or not np.any(corr):
        raise AnalysisError("cannot align the records: no correlation (a constant record?)")
    k = int(lags[int(np.argmax(corr))])
    if k >= 0:
        ref_part, other_part = reference[k:], other
    else:
        ref_part, other_part = reference, other[-k:]
    n = min(ref_part.size, other_part.size)
    if n < 2:
        raise AnalysisError("the aligned records do not overlap")
    norm = math.sqrt(float(np.sum(a**2) * np.sum(b**2)))
    return Alignment(
        lag_samples=k,
        lag=k / rate,
        peak_correlation=float(np.max(corr)) / norm,
        reference=ref_part[:n],
        other=other_part[:n],
    )


def nrmse(reference: np.ndarray, other: np.ndarray) -> float:
    """RMS of the difference over the RMS of the reference."""
    return float(np.sqrt(np.mean((other - reference) ** 2)) / np.sqrt(np.mean(reference**2)))


def correlation(reference: np.ndarray, other: np.ndarray) -> float:
    """Pearson correlation coefficient."""
    return float(np.corrcoef(reference, other)[0, 1])


def spectral_distance_db(
    f: np.ndarray, psd_ref: np.ndarray, psd_other: np.ndarray, band: tuple[float, float]
) -> float:
    """Log-spectral distance √mean[(10 log10(P_other/P_ref))²] over the band [dB]."""
    sel = (f >= band[0]) & (f <= band[1])
    if np.count_nonzero(sel) < 1:
        raise AnalysisError(f"band {band[0]:g}:{band[1]:g} Hz holds no spectral line")
    tiny = np.finfo(float).tiny
    ratio = 10 * np.log10((psd_other[sel] + tiny) / (psd_ref[sel] + tiny))
    return float(np.sqrt(np.mean(ratio**2)))


@dataclass(frozen=True)
class FrequencyResponse:
    f: np.ndarray  # [Hz]
    h: np.ndarray  # H1 = S_xy / S_xx (complex), [response unit / excitation unit]
    coherence: np.ndarray  # γ² in [0, 1]


def frf_h1(
    excitation: np.ndarray, response: np.ndarray, rate: float, resolution: float
) -> FrequencyResponse:
    """H1 estimate and ordinary coherence from Welch cross spectra (Hann, 50 % overlap)."""
    n = min(excitation.size, response.size)
    x, y = excitation[:n], response[:n]
    nperseg = segment_length(n, rate, resolution)
    f, s_xy = scipy.signal.csd(x, y, fs=rate, window="hann", nperseg=nperseg)
    _, s_xx = scipy.signal.welch(x, fs=rate, window="hann", nperseg=nperseg)
    _, coh = scipy.signal.coherence(x, y, fs=rate, window="hann", nperseg=nperseg)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.where(s_xx > 0, s_xy / s_xx, 0.0)
    return FrequencyResponse(f=f, h=h, coherence=coh)


def parse_band(text: str) -> tuple[float, float]:
    """``"LO:HI"`` in Hz → (lo, hi)."""
    lo, sep, hi = text.partition(":")
    try:
        band = (float(lo), float(hi))
    except ValueError:
        band = None
    if not sep or band is None or not all(map(math.isfinite, band)):
        raise AnalysisError(f"band {text!r}: expected LOW:HIGH in Hz, e.g. 2000:8000")
    if not 0 <= band[0] < band[1]:
        raise AnalysisError(f"band {text!r}: expected 0 ≤ LOW < HIGH")
    return band
