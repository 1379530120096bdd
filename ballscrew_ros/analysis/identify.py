"""Model parameters identified from a measured run: the FRF from the axial force to the worktable
acceleration around the main axial resonance, fitted by the linearised model (damping.zeta,
preload.axial_preload and any other numeric parameter, e.g. contact.stiffness_scale), and the
slip factor from the ball-passage order of the envelope.

The linearised model is the one of :func:`ballscrew_ros.analysis.calibrate.axial_mode`: the
static state under the mean axial force, the contact tangent K_t averaged over the ball phases,
K = K_s + K_t, and H(ω) = −ω² [K − ω² M + iωC]⁻¹ at (z_w, z_w) (accelerance, m/s² per N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from ballscrew_ros.analysis.calibrate import MODEL_PHASES, Z_W
from ballscrew_ros.analysis.signals import AnalysisError, FrequencyResponse
from ballscrew_ros.model.build import N_DOF
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.dynamics import axis_matrices, external_force
from ballscrew_ros.params import ModelParams, ParameterError
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.solvers.static import static_equilibrium

#: --fit names → parameter keys
FIT_KEYS = {
    "damping": "damping.zeta",
    "preload": "preload.axial_preload",
    "stiffness_scale": "contact.stiffness_scale",
    "slip": "contact.slip_factor",
}
#: the FRF fit band around the measured peak, as factors of its frequency
BAND_FACTORS = (0.6, 1.5)
#: the measured peak is searched within these factors of the model's main axial mode
SEARCH_BAND = (0.5, 2.0)
#: coherence weights are capped here (γ² → 1 would weigh one bin infinitely)
MAX_COHERENCE = 0.99
#: search interval of a parameter, as factors of its starting value
SEARCH_FACTORS = (0.05, 20.0)


@dataclass(frozen=True)
class FittedValue:
    key: str
    start: float
    value: float
    sigma: float


@dataclass(frozen=True)
class FrfFit:
    """The fitted values and the FRFs of the fit band: measured, model at start and fitted."""

    values: list[FittedValue]
    band: tuple[float, float]
    f: np.ndarray
    measured: np.ndarray        # complex H1 [m/s² per N]
    start_model: np.ndarray
    fitted_model: np.ndarray
    rms_log_residual: float     # weighted RMS of ln|H_model/H_measured| at the fit


def parse_fit(text: str) -> list[str]:
    """``damping,preload,stiffness_scale,slip`` (or parameter keys) → parameter keys."""
    keys = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        key = FIT_KEYS.get(item, item)
        if "." not in key:
            raise AnalysisError(f"--fit {item!r}: expected {', '.join(FIT_KEYS)} or a "
                                "parameter key such as damping.zeta")
        keys.append(key)
    if not keys:
        raise AnalysisError("--fit names no parameter")
    return keys


def _value(params: ModelParams, key: str) -> float:
    group, name = key.split(".")
    try:
        return float(getattr(getattr(params, group), name))
    except AttributeError:
        raise ParameterError(f"{key}: unknown parameter") from None


class LinearModel:
    """Accelerance of the linearised model at ξ under a mean axial force, with C ∝ damping.zeta
    exploited: a change of ζ alone needs no new linearisation."""

    def __init__(self, base: ModelParams, position: float, force_z: float) -> None:
        self.base, self.position, self.force_z = base, position, force_z
        self._cache: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray, float]] = {}

    def _linearise(self, params: ModelParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        key = tuple(sorted((k, v) for k, v in _flat(params).items() if k != "damping.zeta"))
        if key not in self._cache:
            session = Session(params, position=self.position, backend="reference",
                              command=AxisCommand(force=(0.0, 0.0, self.force_z)))
            model = session.model
            mats = axis_matrices(model, self.position, session.damping)
            f_e = external_force(np.array([0.0, 0.0, self.force_z]), np.zeros(3), 0.0, 0.0,
                                 params.geometry.table_mass)
            q = static_equilibrium(model, mats, f_e).q
            tangent = np.zeros((N_DOF, N_DOF))
            for phase in np.arange(MODEL_PHASES) * model.spacing / MODEL_PHASES:
                tangent += contact_state(model, ball_frames(model, float(phase)), q).tangent
            act = model.active
            k = (np.diag(mats.stiffness) + tangent / MODEL_PHASES)[np.ix_(act, act)]
            self._cache[key] = (np.diag(mats.mass[act]), k, mats.damping[np.ix_(act, act)],
                                params.damping.zeta)
            self._zw = int(np.flatnonzero(act).tolist().index(Z_W))
        return self._cache[key]

    def accelerance(self, params: ModelParams, f: np.ndarray) -> np.ndarray:
        m, k, c_ref, zeta_ref = self._linearise(params)
        c = c_ref * (params.damping.zeta / zeta_ref) if zeta_ref > 0 else c_ref
        e = np.zeros(m.shape[0])
        e[self._zw] = 1.0
        h = np.empty(f.size, dtype=complex)
        for i, w in enumerate(2 * math.pi * f):
            h[i] = -w * w * np.linalg.solve(k - w * w * m + 1j * w * c, e)[self._zw]
        return h


def _flat(params: ModelParams) -> dict[str, object]:
    return {f"{g}.{k}": v for g, group in vars(params).items() for k, v in vars(group).items()}


def fit_band(frf: FrequencyResponse, band: tuple[float, float] | None,
             model_hz: float, nyquist: float) -> tuple[float, float]:
    """The given band, or BAND_FACTORS around the highest |H1| (of bins with coherence ≥ 0.5)
    within SEARCH_BAND of the model's main axial mode ``model_hz``."""
    if band is not None:
        return band
    search = (SEARCH_BAND[0] * model_hz, min(SEARCH_BAND[1] * model_hz, nyquist))
    sel = (frf.f >= search[0]) & (frf.f <= search[1]) & (frf.coherence >= 0.5)
    if np.count_nonzero(sel) < 5:
        raise AnalysisError("the force → acceleration FRF has no coherent band to fit "
                            f"(coherence ≥ 0.5 between {search[0]:.4g} and {search[1]:.4g} Hz, "
                            f"around the model's axial mode at {model_hz:.4g} Hz); give "
                            "--frf-band")
    idx = np.flatnonzero(sel)
    peak = float(frf.f[idx[np.argmax(np.abs(frf.h[idx]))]])
    return BAND_FACTORS[0] * peak, min(BAND_FACTORS[1] * peak, nyquist)


def fit_frf(base: ModelParams, keys: list[str], measured: FrequencyResponse,
            band: tuple[float, float], position: float, force_z: float) -> FrfFit:
    """Least squares of ln|H_model| − ln|H_measured| over the band, each bin weighted by
    √(γ²/(1 − γ²)) (the H1 estimate's relative scatter), in the logarithms of the parameters.
    The uncertainties are the formal ones, from the Jacobian and the residual scatter."""
    sel = (measured.f >= band[0]) & (measured.f <= band[1]) & (measured.f > 0)
    if np.count_nonzero(sel) < len(keys) + 3:
        raise AnalysisError(f"the FRF band {band[0]:g}–{band[1]:g} Hz holds too few lines for "
                            f"{len(keys)} parameters")
    f, h_meas = measured.f[sel], measured.h[sel]
    coh = np.clip(measured.coherence[sel], 1e-6, MAX_COHERENCE)
    weight = np.sqrt(coh / (1 - coh))
    starts = np.array([_value(base, k) for k in keys])
    if np.any(starts <= 0):
        raise AnalysisError("the fitted parameters must start from positive values")
    model = LinearModel(base, position, force_z)

    def params_at(x: np.ndarray) -> ModelParams:
        return base.replace({k: float(v) for k, v in zip(keys, np.exp(x))})

    def residual(x: np.ndarray) -> np.ndarray:
        h = model.accelerance(params_at(x), f)
        return weight * np.log(np.abs(h) / np.abs(h_meas))

    x0 = np.log(starts)
    lo, hi = x0 + math.log(SEARCH_FACTORS[0]), x0 + math.log(SEARCH_FACTORS[1])
    for i, key in enumerate(keys):           # keep inside the parameter's own valid range
        if key == "damping.zeta":
            hi[i] = min(hi[i], math.log(1.0))
    sol = scipy.optimize.least_squares(residual, x0, bounds=(lo, hi), diff_step=1e-4,
                                       x_scale=1.0, xtol=1e-10, ftol=1e-12)
    dof = max(sol.fun.size - len(keys), 1)
    s2 = float(np.sum(sol.fun ** 2)) / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        sig_log = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        sig_log = np.full(len(keys), np.nan)
    values = np.exp(sol.x)
    fitted = [FittedValue(k, float(s), float(v), float(v * sl))
              for k, s, v, sl in zip(keys, starts, values, sig_log)]
    return FrfFit(values=fitted, band=band, f=f, measured=h_meas,
                  start_model=model.accelerance(base, f),
                  fitted_model=model.accelerance(params_at(sol.x), f),
                  rms_log_residual=float(np.sqrt(np.mean(sol.fun ** 2))))


def fit_slip(start_slip: float, predicted_order: float, measured_order: float | None,
             resolution: float) -> FittedValue:
    """contact.slip_factor scaled by measured/predicted passage order (the order ∝ slip);
    σ from the order bin over √12."""
    if measured_order is None:
        raise AnalysisError("--fit slip: no ball-passage line in the envelope order spectrum "
                            "near the predicted order (not visible in this log)")
    ratio = measured_order / predicted_order
    return FittedValue("contact.slip_factor", start_slip, start_slip * ratio,
                       start_slip * resolution / math.sqrt(12.0) / predicted_order)

