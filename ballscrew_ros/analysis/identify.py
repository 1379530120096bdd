# SPDX-License-Identifier: Apache-2.0
"""Model parameters identified from a measured run: the FRF from the axial force to the worktable
acceleration around the main axial resonance, fitted by the linearised model (damping.zeta,
preload.axial_preload and any other numeric parameter, e.g. contact.stiffness_scale). (The slip
factor from the ball-passage order of the envelope is fitting.fit_slip's, as the calibration's.)

The linearised model is the one of :func:`ballscrew_ros.analysis.calibrate.axial_mode`: the
static state under the mean axial force, the contact tangent K_t averaged over the ball phases,
K = K_s + K_t, and H(ω) = −ω² [K − ω² M + iωC]⁻¹ at (z_w, z_w) (accelerance, m/s² per N).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from ballscrew_ros.analysis.calibrate import MODEL_PHASES, Z_W
from ballscrew_ros.analysis.fitting import Fitted, Identifiability, correlation, covariance
from ballscrew_ros.analysis.signals import AnalysisError, FrequencyResponse
from ballscrew_ros.model.build import N_DOF, Model, build_model, with_contact
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.dynamics import (
    axis_matrices,
    damping_coefficients,
    external_force,
)
from ballscrew_ros.params import ModelParams, ParameterError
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
#: parameter groups model.build.with_contact keeps (a change elsewhere: a new model)
WITH_CONTACT_KEEPS = ("geometry", "material", "recirculation", "shaft", "integrator", "drive")
#: relative finite-difference step on ln(parameter)
DIFF_STEP = 1e-4
#: two fitted parameters whose estimates correlate this strongly cannot be told apart by the
#: FRF (the preload force and the stiffness scale: the contact tangent of a ball is
#: 3/2 K^{2/3} Q^{1/3} and the loads Q under a force do not depend on K, so the resonance sees
#: nearly only s^{2/3} F_p^{1/3})
MAX_CORRELATION = 0.99


@dataclass(frozen=True)
class FrfFit:
    """The fitted values and the FRFs of the fit band: measured, model at start and fitted."""

    values: list[Fitted]
    band: tuple[float, float]
    f: np.ndarray
    measured: np.ndarray  # complex H1 [m/s² per N]
    start_model: np.ndarray
    fitted_model: np.ndarray
    rms_log_residual: float  # weighted RMS of ln|H_model/H_measured| at the fit


def parse_fit(text: str) -> list[str]:
    """``damping,preload,stiffness_scale,slip`` (or parameter keys) → parameter keys."""
    keys = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        key = FIT_KEYS.get(item, item)
        if "." not in key:
            raise AnalysisError(
                f"--fit {item!r}: expected {', '.join(FIT_KEYS)} or a "
                "parameter key such as damping.zeta"
            )
        keys.append(key)
    if not keys:
        raise AnalysisError("--fit names no parameter")
    return keys


def _value(params: ModelParams, key: str) -> float:
    """The parameter's value; a preload form the parameters do not give is the one that
    follows from the other (F_p [N] also when the preload is given as the interference)."""
    if key == "preload.axial_preload":
        return build_model(params).preload_force
    if key == "preload.interference":
        return build_model(params).delta0
    group, name = key.split(".")
    try:
        return float(getattr(getattr(params, group), name))
    except (AttributeError, TypeError):
        raise ParameterError(f"{key}: unknown or non-numeric parameter") from None


class LinearModel:
    """Accelerance of the linearised model at ξ under a mean axial force, with C ∝ damping.zeta
    exploited: a change of ζ alone needs no new linearisation, and one of the contact
    constants alone (stiffness scale, preload) no new shaft tables."""

    def __init__(self, base: ModelParams, position: float, force_z: float) -> None:
        self.base, self.position, self.force_z = base, position, force_z
        self._base_model = build_model(base)
        self._cache: dict[
            tuple[tuple[str, object], ...], tuple[np.ndarray, np.ndarray, np.ndarray, float]
        ] = {}

    def _model(self, params: ModelParams) -> Model:
        same = all(getattr(params, g) == getattr(self.base, g) for g in WITH_CONTACT_KEEPS)
        if same and params.contact.hertz_method == self.base.contact.hertz_method:
            return with_contact(self._base_model, params)
        return build_model(params)

    def _linearise(self, params: ModelParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        key = tuple(sorted((k, v) for k, v in _flat(params).items() if k != "damping.zeta"))
        if key not in self._cache:
            model = self._model(params)
            mats = axis_matrices(model, self.position, damping_coefficients(model, self.position))
            f_e = external_force(
                np.array([0.0, 0.0, self.force_z]),
                np.zeros(3),
                0.0,
                0.0,
                params.geometry.table_mass,
            )
            # the nut where the lead error and a screw spall are read, as a Session puts it
            nut = self.position * params.geometry.screw_length
            q = static_equilibrium(model, mats, f_e, nut_position=nut).q
            tangent = np.zeros((N_DOF, N_DOF))
            for phase in np.arange(MODEL_PHASES) * model.spacing / MODEL_PHASES:
                frames = ball_frames(model, float(phase), 0.0, nut)
                cs = contact_state(model, frames, q)
                assert cs.tangent is not None
                tangent += cs.tangent
            act = model.active
            k = (np.diag(mats.stiffness) + tangent / MODEL_PHASES)[np.ix_(act, act)]
            self._cache[key] = (
                np.diag(mats.mass[act]),
                k,
                mats.damping[np.ix_(act, act)],
                params.damping.zeta,
            )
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


def fit_band(
    frf: FrequencyResponse, band: tuple[float, float] | None, model_hz: float, nyquist: float
) -> tuple[float, float]:
    """The given band, or BAND_FACTORS around the highest |H1| (of bins with coherence ≥ 0.5)
    within SEARCH_BAND of the model's main axial mode ``model_hz``."""
    if band is not None:
        return band
    search = (SEARCH_BAND[0] * model_hz, min(SEARCH_BAND[1] * model_hz, nyquist))
    sel = (frf.f >= search[0]) & (frf.f <= search[1]) & (frf.coherence >= 0.5)
    if np.count_nonzero(sel) < 5:
        raise AnalysisError(
            "the force → acceleration FRF has no coherent band to fit "
            f"(coherence ≥ 0.5 between {search[0]:.4g} and {search[1]:.4g} Hz, "
            f"around the model's axial mode at {model_hz:.4g} Hz); give "
            "--frf-band"
        )
    idx = np.flatnonzero(sel)
    peak = float(frf.f[idx[np.argmax(np.abs(frf.h[idx]))]])
    return BAND_FACTORS[0] * peak, min(BAND_FACTORS[1] * peak, nyquist)


def fit_frf(
    base: ModelParams,
    keys: list[str],
    measured: FrequencyResponse,
    band: tuple[float, float],
    position: float,
    force_z: float,
) -> FrfFit:
    """Least squares of ln|H_model| − ln|H_measured| over the band, each bin weighted by
    √(γ²/(1 − γ²)) (the H1 estimate's relative scatter), in the logarithms of the parameters.
    The uncertainties are the formal ones, from the Jacobian and the residual scatter. Keys the
    FRF cannot tell apart (estimates correlated beyond MAX_CORRELATION, or a singular Jacobian)
    raise AnalysisError instead of giving numbers."""
    sel = (measured.f >= band[0]) & (measured.f <= band[1]) & (measured.f > 0)
    if np.count_nonzero(sel) < len(keys) + 3:
        raise AnalysisError(
            f"the FRF band {band[0]:g}–{band[1]:g} Hz holds too few lines for "
            f"{len(keys)} parameters"
        )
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
        r: np.ndarray = weight * np.log(np.abs(h) / np.abs(h_meas))
        return r

    x0 = np.log(starts)
    lo, hi = x0 + math.log(SEARCH_FACTORS[0]), x0 + math.log(SEARCH_FACTORS[1])
    for i, key in enumerate(keys):  # keep inside the parameter's own valid range
        if key == "damping.zeta":
            hi[i] = min(hi[i], math.log(1.0))
    _covariance(_jacobian(residual, x0), keys, band)  # fail before the search, not after
    sol = scipy.optimize.least_squares(
        residual, x0, bounds=(lo, hi), diff_step=DIFF_STEP, x_scale=1.0, xtol=1e-10, ftol=1e-12
    )
    dof = max(sol.fun.size - len(keys), 1)
    s2 = float(np.sum(sol.fun**2)) / dof
    sig_log = np.sqrt(np.diag(_covariance(sol.jac, keys, band)) * s2)
    values = np.exp(sol.x)
    fitted = [
        Fitted(k, float(v), float(v * sl), float(s))
        for k, s, v, sl in zip(keys, starts, values, sig_log)
    ]
    return FrfFit(
        values=fitted,
        band=band,
        f=f,
        measured=h_meas,
        start_model=model.accelerance(base, f),
        fitted_model=model.accelerance(params_at(sol.x), f),
        rms_log_residual=float(np.sqrt(np.mean(sol.fun**2))),
    )


def _jacobian(residual: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    """Forward differences of the residual in ln(parameters), steps DIFF_STEP·max(1, |x|). Not
    least_squares(max_nfev=1).jac: scipy's step is diff_step·|x|, so at ln 1 = 0 (a stiffness
    scale's start) √eps ≈ 1.5e-8, below what the linearisation's static solution resolves."""
    r0 = residual(x)
    cols = []
    for i in range(x.size):
        step = np.zeros(x.size)
        step[i] = DIFF_STEP * max(1.0, abs(x[i]))
        cols.append((residual(x + step) - r0) / step[i])
    return np.column_stack(cols)


#: what the FRF fit identifies: a key the FRF depends on at all, a Jacobian within 1e12 of
#: singular
FRF_IDENTIFIABILITY = Identifiability(
    min_sensitivity=0.0,
    min_singular_ratio=1e-12,
    insensitive="the FRF does not depend on it",
    degenerate="the FRF determines only a combination of them",
)


def _covariance(jac: np.ndarray, keys: list[str], band: tuple[float, float]) -> np.ndarray:
    """(JᵀJ)⁻¹ of the fit in ln(parameters); AnalysisError where the FRF in the band does not
    depend on a key, or determines only a combination of two."""
    where = f"from the FRF in {band[0]:.4g}–{band[1]:.4g} Hz"
    cov = covariance(jac, keys, where, FRF_IDENTIFIABILITY)
    corr = correlation(cov)
    for i in range(len(keys)):
        for j in range(i + 1, len(keys)):
            if abs(corr[i, j]) > MAX_CORRELATION:
                raise AnalysisError(
                    f"cannot identify {keys[i]} and {keys[j]} separately {where}: their "
                    f"estimates correlate {corr[i, j]:+.4f} (the axial resonance sees nearly "
                    "one combination of them); fit one of them and take the other from the "
                    "parameters or from a static load–deflection test"
                )
    return cov
