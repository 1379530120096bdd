# SPDX-License-Identifier: Apache-2.0
"""Model parameters from measurements: damping (hammer test), ball slip, main axial resonance.

Each fit returns its value with an uncertainty and the partial parameter tree it implies, which
:func:`write_params` merges into a YAML file that ``load_params(path)`` accepts.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.optimize
import yaml

from ballscrew_ros.analysis import signals
from ballscrew_ros.analysis.fitting import Fitted
from ballscrew_ros.analysis.metrics import passage_match, screw_prediction
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.model.build import DOF_NAMES, build_model
from ballscrew_ros.operating_point import DEFAULT_POSITION, Load
from ballscrew_ros.params import PRELOAD_FORMS, ModelParams, load_params, read_yaml
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.solvers.modal import linear_modes
from ballscrew_ros.units import feed_to_mm_min

#: zero padding of an impulse response before its FFT (finer bins for the half-power points)
IMPULSE_ZERO_PAD = 4
#: a hammer record is kept for this many decay time constants after the hit (e^-8 ≈ 3e-4)
TRUNCATE_DECAYS = 8.0
#: spectral lines per half-power bandwidth in the second pass
HALF_POWER_BINS = 50
#: ... but no FFT longer than this (memory)
MAX_FFT = 2**22
#: ball phases (over one ball spacing) at which the linearised model is evaluated
MODEL_PHASES = 8
#: the worktable's axial DOF
Z_W = DOF_NAMES.index("z_w")
#: damping.zeta at which the modal-to-parameter damping factor is evaluated
REFERENCE_ZETA = 0.05


# -- hammer test: half-power damping ---------------------------------------------------------


@dataclass(frozen=True)
class HalfPower:
    """ζ = (ω2 − ω1)/(2ωp) from the −3 dB points, and a single-DOF fit as a cross-check."""

    peak_hz: float
    lower_hz: float
    upper_hz: float
    zeta: Fitted  # modal_zeta, σ: the fit's standard error ⊕ |ζ − ζ_fit|
    zeta_fit: float  # least-squares single-DOF fit
    peak_fit: Fitted  # peak_fit_hz: the single-DOF fit's natural frequency ± its
    # standard error (NaN when the fit failed)


def impulse_frf(
    response: np.ndarray,
    rate: float,
    excitation: np.ndarray | None = None,
    n_fft: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(f, |H|) of a hammer record: |Y/X| with a force record, else |Y| (a short hit has a flat
    force spectrum), over the whole zero-padded record (rectangular window: it decays)."""
    n = max(n_fft or 0, response.size * IMPULSE_ZERO_PAD)
    y = np.fft.rfft(response, n)
    f = np.fft.rfftfreq(n, 1.0 / rate)
    if excitation is None:
        return f, np.abs(y)
    x = np.fft.rfft(excitation[: response.size], n)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.where(np.abs(x) > 0, np.abs(y) / np.abs(x), 0.0)
    return f, h


def _crossing(f: np.ndarray, mag: np.ndarray, level: float, start: int, step: int) -> float:
    """Frequency where |H| falls through ``level`` walking from bin ``start`` by ``step``."""
    i = start
    while 0 <= i + step < mag.size and mag[i + step] >= level:
        i += step
    j = i + step
    if not 0 <= j < mag.size:
        raise AnalysisError(
            "the half-power point lies outside the spectrum: widen the band or use a longer record"
        )
    # linear interpolation between bins i (above the level) and j (below)
    return float(f[i] + (f[j] - f[i]) * (mag[i] - level) / (mag[i] - mag[j]))


def _sdof_magnitude(f: np.ndarray, amp: float, power: float, fn: float, zeta: float) -> np.ndarray:
    """A r^b / √((1 − r²)² + (2ζr)²), r = f/fn: a single-DOF receptance (b = 0), mobility
    (b = 1) or accelerance (b = 2); b is fitted, so the response quantity need not be known."""
    r = f / fn
    return amp * r**power / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2)


def half_power_damping(
    f: np.ndarray, mag: np.ndarray, band: tuple[float, float] | None = None
) -> HalfPower:
    """Half-power bandwidth of the highest peak of |H| in ``band``: ζ = (f2 − f1)/(2 f_p)."""
    sel = np.flatnonzero((f > 0) if band is None else (f >= band[0]) & (f <= band[1]))
    if sel.size < 5:
        raise AnalysisError("the band holds fewer than 5 spectral lines: widen it")
    p = int(sel[np.argmax(mag[sel])])
    if p in (sel[0], sel[-1]):
        raise AnalysisError(
            f"the highest |H| in the band is at its edge ({f[p]:.4g} Hz): "
            "no resonance peak inside the band"
        )
    spec = signals.Spectrum(f=f, amplitude=mag, resolution=float(f[1] - f[0]))
    peak = signals.refine_peak(spec, p)
    level = peak.amplitude / math.sqrt(2.0)
    f1 = _crossing(f, mag, level, p, -1)
    f2 = _crossing(f, mag, level, p, +1)
    zeta = (f2 - f1) / (2.0 * peak.hz)
    # single-DOF fit over ± 3 half-power bandwidths, as a check and for the uncertainty
    width = f2 - f1
    near = (f >= peak.hz - 3 * width) & (f <= peak.hz + 3 * width) & (f > 0)
    try:
        popt, pcov = scipy.optimize.curve_fit(
            _sdof_magnitude,
            f[near],
            mag[near],
            p0=(peak.amplitude * 2 * zeta, 0.0, peak.hz, zeta),
            bounds=([0, -4, f[near][0], 1e-5], [np.inf, 4, f[near][-1], 1.0]),
        )
        zeta_fit, fn_fit = float(popt[3]), float(popt[2])
        fit_sigma, fn_sigma = float(np.sqrt(pcov[3, 3])), float(np.sqrt(pcov[2, 2]))
    except (RuntimeError, ValueError):
        zeta_fit = fn_fit = fit_sigma = fn_sigma = float("nan")
    sigma = (
        math.hypot(fit_sigma, zeta - zeta_fit)
        if math.isfinite(zeta_fit)
        else (spec.resolution / math.sqrt(6.0)) / (2 * peak.hz)
    )
    return HalfPower(
        peak_hz=peak.hz,
        lower_hz=f1,
        upper_hz=f2,
        zeta=Fitted("modal_zeta", zeta, sigma),
        zeta_fit=zeta_fit,
        peak_fit=Fitted("peak_fit_hz", fn_fit, fn_sigma),
    )


def hammer_damping(
    response: np.ndarray,
    rate: float,
    excitation: np.ndarray | None = None,
    band: tuple[float, float] | None = None,
) -> HalfPower:
    """Half-power damping of a hammer record, in two passes: the whole record gives a first ζ
    and f_p; then the record is cut TRUNCATE_DECAYS time constants 1/(ζω_p) after the hit
    (beyond that it holds only noise, which would notch the half-power points) and
    zero-padded to HALF_POWER_BINS bins per half-power bandwidth."""
    first = half_power_damping(*impulse_frf(response, rate, excitation), band)
    onset = int(np.argmax(np.abs(response)))
    tau = 1.0 / (max(first.zeta.value, 1e-6) * 2 * math.pi * first.peak_hz)
    end = min(response.size, onset + int(math.ceil(TRUNCATE_DECAYS * tau * rate)))
    bandwidth = max(first.upper_hz - first.lower_hz, 1e-9)
    n_fft = min(MAX_FFT, int(2 ** math.ceil(math.log2(HALF_POWER_BINS * rate / bandwidth))))
    cut = excitation[:end] if excitation is not None else None
    return half_power_damping(*impulse_frf(response[:end], rate, cut, n_fft), band)


def damping_coefficient(zeta: float, mass: float, peak_hz: float) -> float:
    """c = 2ζ m ω_p [N·s/m]  (the paper's rule)."""
    return 2.0 * zeta * mass * 2.0 * math.pi * peak_hz


# -- the model's main axial mode -------------------------------------------------------------


@dataclass(frozen=True)
class AxialMode:
    """The linearised model's main worktable-z mode, over MODEL_PHASES ball phases."""

    frequency_hz: float  # mean over the ball phases
    frequency_spread_hz: float  # standard deviation over the ball phases
    modal_damping: float  # ζ of that mode, mean over the phases
    table_fraction: float  # share of the mode's kinetic energy in z_w


def axial_mode(
    params: ModelParams, position: float = DEFAULT_POSITION, force_z: float = 0.0
) -> AxialMode:
    """The mode of (K_s + K_t) φ = ω² M φ at the static state with the largest share of kinetic
    energy in z_w, at MODEL_PHASES ball phases, and its damping ratio (Modes.damping_ratio)."""
    # a bracket end of a fit may lie beyond check_physical: only the linearised state here
    session = Session(
        params,
        position=position,
        backend="reference",
        command=AxisCommand(load=Load.axial(force_z)),
        physical_check=False,
    )
    model, mats, q = session.model, session.matrices, session.state.q
    freqs, zetas, fractions = [], [], []
    for phase in np.arange(MODEL_PHASES) * model.spacing / MODEL_PHASES:
        modes = linear_modes(model, mats, q, float(phase), nut_position=session.origin)
        i = modes.dominant_index(Z_W)
        freqs.append(float(modes.omega[i]) / (2 * math.pi))
        fractions.append(float(modes.energy_share(Z_W)[i]))
        zetas.append(modes.damping_ratio(i, mats.damping))
    return AxialMode(
        frequency_hz=float(np.mean(freqs)),
        frequency_spread_hz=float(np.std(freqs)),
        modal_damping=float(np.mean(zetas)),
        table_fraction=float(np.mean(fractions)),
    )


def _solve(fun: Callable[[float], float], lo: float, hi: float, what: str) -> float:
    """Root of fun in [lo, hi]; no sign change is an AnalysisError naming ``what``."""
    f_lo, f_hi = fun(lo), fun(hi)
    if f_lo * f_hi > 0:
        raise AnalysisError(
            f"no {what} in [{lo:.4g}, {hi:.4g}] reaches the target "
            f"(misfit {f_lo:+.4g} at the low end, {f_hi:+.4g} at the high end)"
        )
    return float(scipy.optimize.brentq(fun, lo, hi, xtol=1e-10 * max(abs(lo), abs(hi)), rtol=1e-10))


def model_zeta_for(
    params: ModelParams, modal_zeta: float, position: float = DEFAULT_POSITION
) -> float:
    """The damping.zeta parameter whose main axial mode has the modal damping ``modal_zeta``.
    c_z acts across the nut and from the shaft to ground, so the two differ; C ∝ damping.zeta
    and ζ_modal = φᵀCφ/(2ω) is linear in C, so one evaluation gives the factor."""
    reference = params.replace({"damping.zeta": REFERENCE_ZETA})
    return REFERENCE_ZETA * modal_zeta / axial_mode(reference, position).modal_damping


# -- resonance: a parameter that puts the main axial mode at the measured frequency -----------

#: parameters a resonance fit may move, with their search interval as factors of the start value
RESONANCE_PARAMETERS = {
    "preload.axial_preload": (0.02, 50.0),
    "material.youngs_modulus": (0.1, 10.0),  # a stiffness scale of the nut and the shaft
    "shaft.diameter": (0.3, 3.0),
    "geometry.contact_angle_deg": None,  # absolute bounds below
}
CONTACT_ANGLE_BOUNDS = (10.0, 80.0)
#: the record is split into this many parts to estimate the measured frequency's error
RESONANCE_PARTS = 8
#: ... when each part holds at least this many (half-overlapping) Welch segments
RESONANCE_SEGMENTS_PER_PART = 3


@dataclass(frozen=True)
class ResonanceFit:
    """A parameter value that puts the model's main axial mode at the measured frequency; its σ
    from the measured frequency's uncertainty and the mode's spread over the ball phases."""

    fitted: Fitted
    measured_hz: float
    measured_sigma_hz: float
    model_start_hz: float
    model_fit_hz: float
    model_spread_hz: float
    sensitivity: float  # d f / d parameter [Hz per unit]


def _get(params: ModelParams, dotted: str) -> float:
    if dotted == "preload.axial_preload":  # F_p also when the preload is an interference
        return build_model(params).preload_force
    group, key = dotted.split(".")
    return float(getattr(getattr(params, group), key))


def fit_resonance(
    params: ModelParams,
    measured_hz: float,
    measured_sigma_hz: float,
    parameter: str = "preload.axial_preload",
    position: float = DEFAULT_POSITION,
    force_z: float = 0.0,
) -> ResonanceFit:
    """Root finding on the parameter so that the model's main axial mode is at measured_hz."""
    if parameter not in RESONANCE_PARAMETERS:
        raise AnalysisError(
            f"resonance parameter {parameter!r}: expected one of {', '.join(RESONANCE_PARAMETERS)}"
        )
    start = _get(params, parameter)
    factors = RESONANCE_PARAMETERS[parameter]
    lo, hi = CONTACT_ANGLE_BOUNDS if factors is None else (start * factors[0], start * factors[1])

    def model_hz(value: float) -> float:
        return axial_mode(params.replace({parameter: value}), position, force_z).frequency_hz

    value = _solve(
        lambda v: model_hz(v) - measured_hz,
        lo,
        hi,
        f"{parameter} (main axial mode in Hz minus the measured {measured_hz:.5g} Hz)",
    )
    mode = axial_mode(params.replace({parameter: value}), position, force_z)
    h = 1e-3 * value
    slope = (model_hz(value + h) - model_hz(value - h)) / (2 * h)
    sigma = math.hypot(measured_sigma_hz, mode.frequency_spread_hz) / abs(slope)
    return ResonanceFit(
        fitted=Fitted(parameter, value, sigma, start),
        measured_hz=measured_hz,
        measured_sigma_hz=measured_sigma_hz,
        model_start_hz=axial_mode(params, position, force_z).frequency_hz,
        model_fit_hz=mode.frequency_hz,
        model_spread_hz=mode.frequency_spread_hz,
        sensitivity=slope,
    )


def resonance_peak(
    x: np.ndarray, rate: float, resolution: float, band: tuple[float, float]
) -> tuple[float, float]:
    """(natural frequency, its standard error) [Hz] of the highest resonance in the band: a
    single-DOF fit to the Welch amplitude spectrum (the undamped natural frequency, as the
    model's). The error comes from the scatter of the same fit over RESONANCE_PARTS disjoint
    parts of the record (the fit's own covariance is optimistic: Welch bins are correlated);
    a record too short to split falls back on that covariance, or on a bin over √12."""
    whole = _resonance_fit(x, rate, resolution, band)
    part_len = x.size // RESONANCE_PARTS
    nperseg = rate / resolution  # Welch segments overlap by half
    if part_len >= (RESONANCE_SEGMENTS_PER_PART + 1) / 2 * nperseg:
        parts = [
            _resonance_fit(x[k * part_len : (k + 1) * part_len], rate, resolution, band)[0]
            for k in range(RESONANCE_PARTS)
        ]
        return whole[0], float(np.std(parts, ddof=1)) / math.sqrt(RESONANCE_PARTS)
    return whole


def _resonance_fit(
    x: np.ndarray, rate: float, resolution: float, band: tuple[float, float]
) -> tuple[float, float]:
    spec = signals.amplitude_spectrum(x, rate, resolution)
    hp = half_power_damping(spec.f, spec.amplitude, band)
    if math.isfinite(hp.peak_fit.value) and math.isfinite(hp.peak_fit.sigma):
        return hp.peak_fit.value, hp.peak_fit.sigma
    return hp.peak_hz, spec.resolution / math.sqrt(12.0)


# -- ball slip --------------------------------------------------------------------------------


@dataclass(frozen=True)
class SlipPoint:
    """One log's measured ball-passage line against the model's prediction."""

    feed_velocity: float  # [m/s]
    predicted_hz: float  # with the starting slip factor
    measured_hz: float
    sigma_hz: float


def slip_point(
    x: np.ndarray,
    rate: float,
    feed_velocity: float,
    params: ModelParams,
    resolution: float,
    window: float,
    band: tuple[float, float] | None,
    harmonic: int = 1,
) -> SlipPoint:
    """The measured ball-passage line of one log (its ``harmonic``-th multiple, divided back)."""
    predicted = screw_prediction(params, feed_velocity).ball_passage_hz
    env = signals.envelope_spectrum(x, rate, resolution, band)
    match = passage_match(env, harmonic * predicted, window)
    if match.measured_hz is None:
        raise AnalysisError(
            f"feed {feed_to_mm_min(feed_velocity):g} mm/min: no envelope line "
            "within "
            f"±{100 * window:g} % of {harmonic * predicted:.5g} Hz"
        )
    return SlipPoint(
        feed_velocity,
        predicted,
        match.measured_hz / harmonic,
        env.resolution / math.sqrt(12.0) / harmonic,
    )


# -- output ----------------------------------------------------------------------------------


def write_params(
    path: Path,
    tree: dict[str, dict[str, Any]],
    start: Path | None = None,
    tool: str = "ballscrew-calibrate",
    *,
    merge: bool = True,
) -> dict[str, Any]:
    """Merge a partial parameter tree into the YAML at ``path`` and return the document written.

    The base is the file at ``path`` if it exists and ``merge`` (successive calibrations add
    up there), else the starting parameter file ``start`` (so the result can replace it; it
    may be ``path`` itself, read before it is replaced), else nothing. Either may hold its
    tree at the top level or under ``ballscrew:`` (then the fitted groups go there, where
    load_params reads them, and the rest of the document stays). A fitted preload form
    replaces the other one. The result must load with load_params. ``tool``: the command
    named in the file's header."""
    base = path if merge and path.exists() else start
    document: dict[str, Any] = {}
    if base is not None:
        load_params(base)  # the base must be a valid tree before we add to it
        document = read_yaml(base)
    merged = document.setdefault("ballscrew", {}) if "ballscrew" in document else document
    for group, values in tree.items():
        target = merged.setdefault(group, {})
        if group == "preload":
            for form in PRELOAD_FORMS:
                if form not in values:
                    target.pop(form, None)
        target.update({k: None if v is None else float(v) for k, v in values.items()})
    text = f"# Fitted by {tool}; load with load_params(path) or --params.\n" + yaml.safe_dump(
        document, sort_keys=True
    )
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text)
    load_params(tmp)  # raises ParameterError if a fitted value is out of range
    tmp.replace(path)
    return document
