# SPDX-License-Identifier: Apache-2.0
"""A measured motor torque (or current) against the twin's servo drive (issue 20 item 4): both
on the twin's time base, the whole run's figures and the mean torque per constant-feed segment,
which is what the drive's friction (drive.friction_*) sets at a steady feed: T = T_c + c_v ω +
T_p + the load's share, so the segment means against the feed are what a friction fit reads.

SI: torque [N m]; a measured current [A] becomes a torque through drive.torque_constant K_t
(T = K_t I, the relation the node's servo/state uses the other way round)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ballscrew_ros.analysis.fitting import Fitted, Identifiability, covariance
from ballscrew_ros.analysis.loaders import Signal
from ballscrew_ros.analysis.motion import Segment
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.params import ModelParams
from ballscrew_ros.units import feed_to_mm_min


@dataclass(frozen=True)
class MotorComparison:
    """The measured and the simulated motor torque on the twin's time base t [s], [N m]."""

    name: str  # the measured channel
    source_units: str  # N m or A
    measured: np.ndarray
    simulated: np.ndarray
    segments: list[tuple[Segment, float, float]]  # (segment, measured, simulated mean)


def check_servo(params: ModelParams) -> None:
    """A motor channel needs the servo drive: the kinematic axis has no motor torque."""
    if params.drive.model != "servo":
        raise AnalysisError(
            "a measured motor torque or current (--torque-col/--torque-topic) "
            "is compared with the servo drive's: give --set drive.model=servo"
        )


def measured_torque(motor: Signal, params: ModelParams, t: np.ndarray) -> np.ndarray:
    """``motor`` (torque or current) on the time base ``t`` by linear interpolation, as torque
    [N m]."""
    scale = params.drive.torque_constant if motor.source_units == "A" else 1.0  # T = K_t I
    torque: np.ndarray = scale * np.interp(t, motor.times, motor.values)
    return torque


def compare_motor(
    motor: Signal,
    params: ModelParams,
    t: np.ndarray,
    simulated: np.ndarray,
    segments: list[Segment],
) -> MotorComparison:
    """``motor`` as torque on the time base ``t`` beside the ``simulated`` motor torque; the
    means over each segment."""
    measured = measured_torque(motor, params, t)
    means = []
    for seg in segments:
        rows = (t >= seg.t_start) & (t <= seg.t_end)
        if rows.any():
            means.append((seg, float(measured[rows].mean()), float(simulated[rows].mean())))
    return MotorComparison(
        name=motor.name,
        source_units=motor.source_units,
        measured=measured,
        simulated=np.asarray(simulated, float),
        segments=means,
    )


def motor_entry(c: MotorComparison) -> dict[str, Any]:
    """twin.json's motor_torque block [N m]."""
    diff = c.simulated - c.measured
    both_vary = np.std(c.measured) > 0 and np.std(c.simulated) > 0
    return {
        "channel": c.name,
        "source_units": c.source_units,
        "units": "N m",
        "measured_mean": float(c.measured.mean()),
        "simulated_mean": float(c.simulated.mean()),
        "measured_rms": float(np.sqrt(np.mean(c.measured**2))),
        "simulated_rms": float(np.sqrt(np.mean(c.simulated**2))),
        "rms_difference": float(np.sqrt(np.mean(diff**2))),
        "correlation": (float(np.corrcoef(c.measured, c.simulated)[0, 1]) if both_vary else None),
        "segments": [
            {
                "t_start": seg.t_start,
                "t_end": seg.t_end,
                "feed_mm_min": feed_to_mm_min(seg.feed_velocity),
                "measured_mean": m,
                "simulated_mean": s,
                "difference": s - m,
            }
            for seg, m, s in c.segments
        ],
    }


#: the motor friction terms a measured torque identifies (docs/model.md "Drive"): the torque
#: each adds at motor speed ω, c_v ω and T_c tanh(ω/ω_ε)
FRICTION_KEYS = ("drive.friction_viscous", "drive.friction_coulomb")
#: the smallest singular value of the column-normalised regressors, relative to the largest,
#: that still separates the terms (one feed only leaves ~2e-4: ω's ripple; three feeds 0.2)
SEPARABLE = 0.01
#: what the constant-feed segments identify (analysis/fitting.covariance, the FRF and the
#: static fits' check): a term whose regressor is zero there (the motor stood still) is not
#: seen; below SEPARABLE the terms are not told apart
FRICTION_IDENTIFIABILITY = Identifiability(
    min_sensitivity=0.0,
    min_singular_ratio=SEPARABLE,
    insensitive="the motor torque there does not depend on it (the motor stood still)",
    degenerate="their motor speeds determine only {rank} combination(s) of them; the viscous "
    "and the Coulomb term need at least two different feeds (or a reversal)",
)
#: where the friction terms are identified from, in the refusals
FRICTION_ROWS = "from the constant-feed segments"


def friction_regressors(key: str, omega: np.ndarray, smoothing: float) -> np.ndarray:
    """The torque a unit of ``key`` adds at motor speed ω [rad/s]: ω (viscous, c_v ω) or
    tanh(ω/ω_ε) (Coulomb, T_c tanh(ω/ω_ε), the smoothed sign the model applies)."""
    return omega if key == "drive.friction_viscous" else np.tanh(omega / smoothing)


def fit_friction(
    keys: list[str], params: ModelParams, omega: np.ndarray, residual: np.ndarray
) -> list[Fitted]:
    """Linear least squares of ``residual`` = measured − the model's torque without the
    friction terms ``keys`` (both on one time base, the model's motor speed ω [rad/s]) on
    their regressors: the fitted values, σ from the residuals, σ² = RSS/(n − p) (XᵀX)⁻¹ (the
    residuals are correlated in time, so σ is a lower bound). AnalysisError ("cannot identify
    …", fitting.covariance's) when the rows are too few, a term's regressor is zero or the run
    does not separate the terms (one speed only: ω and sign ω are proportional); and when a
    value comes out negative (the measured torque has less friction than the model's other
    terms give)."""
    x = np.column_stack(
        [friction_regressors(k, omega, params.drive.friction_smoothing) for k in keys]
    )
    if residual.size <= len(keys):  # σ² = RSS/(n − p) needs a row more than the unknowns
        raise AnalysisError(
            f"cannot identify {', '.join(keys)} {FRICTION_ROWS}: {residual.size} row(s) there, "
            f"{len(keys)} unknown(s) need at least {len(keys) + 1}"
        )
    inverse = covariance(x, keys, FRICTION_ROWS, FRICTION_IDENTIFIABILITY)  # (XᵀX)⁻¹
    coef = np.linalg.lstsq(x, residual, rcond=None)[0]
    scale = float(np.sum((residual - x @ coef) ** 2)) / (residual.size - len(keys))
    sigma = np.sqrt(np.diag(scale * inverse))
    out = [
        Fitted(k, float(c), float(s), float(getattr(params.drive, k.split(".")[1])))
        for k, c, s in zip(keys, coef, sigma)
    ]
    negative = [v for v in out if v.value < 0.0]
    if negative:
        raise AnalysisError(
            "; ".join(
                f"fitted {v.key} = {v.value:.4g} ± {v.sigma:.2g} is negative" for v in negative
            )
            + ": the measured torque has less friction at the motor than "
            "the model's other terms (preload drag, efficiency: drive.friction_preload_scale, "
            "drive.friction_rolling) give"
        )
    return out
