# SPDX-License-Identifier: Apache-2.0
"""What every fit gives: a value ± 1σ (:class:`Fitted`); the one covariance of a nonlinear
least-squares fit, checked for what its data do not identify (:func:`covariance`, the FRF fit's
and the static fit's); and the one slip fit, which the calibration (several logs at several
feeds) and the twin (one run's envelope order) share."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ballscrew_ros.analysis.signals import AnalysisError

SLIP_KEY = "contact.slip_factor"


@dataclass(frozen=True)
class Fitted:
    """A fitted value with its 1σ uncertainty: ``key`` names the parameter (or the quantity)
    it sets, ``start`` is the value the fit started from (None where there is none, e.g. a
    modal damping measured directly)."""

    key: str
    value: float
    sigma: float
    start: float | None = None

    def entry(self) -> dict[str, Any]:
        """The ``{value, sigma, start}`` block of the reports' JSON."""
        return {"value": self.value, "sigma": self.sigma, "start": self.start}


@dataclass(frozen=True)
class Identifiability:
    """When a fit's data identify its unknowns, judged on the Jacobian J of its residuals (rows)
    by its unknowns (columns), and why not in its words: the AnalysisError says ``cannot
    identify <unknowns> <where>: <reason>``."""

    #: a column norm of J at or below this: the data do not depend on that unknown
    min_sensitivity: float
    #: the smallest singular value of the column-normalised J, relative to the largest, that
    #: still tells the unknowns apart
    min_singular_ratio: float
    #: the reason when the data do not depend on an unknown
    insensitive: str
    #: the reason when they determine only combinations of the unknowns; ``{rank}`` is how many
    degenerate: str


def covariance(
    jac: np.ndarray, names: Sequence[str], where: str, rules: Identifiability
) -> np.ndarray:
    """(JᵀJ)⁻¹ of a least-squares fit (times the residual variance, the unknowns' covariance),
    computed on the column-normalised J: the columns' scales differ by orders (a logarithm
    against an offset in µm). AnalysisError naming the unknowns the data do not depend on, or
    all of them when the data determine only combinations of them."""
    norms = np.linalg.norm(jac, axis=0)
    dead = [n for n, v in zip(names, norms) if v <= rules.min_sensitivity]
    if dead:
        raise AnalysisError(f"cannot identify {', '.join(dead)} {where}: {rules.insensitive}")
    scaled = jac / norms
    sv = np.linalg.svd(scaled, compute_uv=False)
    if sv[-1] < rules.min_singular_ratio * sv[0]:
        rank = int(np.sum(sv >= rules.min_singular_ratio * sv[0]))
        raise AnalysisError(
            f"cannot identify {', '.join(names)} {where}: {rules.degenerate.format(rank=rank)}"
        )
    return np.linalg.inv(scaled.T @ scaled) / np.outer(norms, norms)


def correlation(cov: np.ndarray) -> np.ndarray:
    """The correlation matrix of a covariance (of (JᵀJ)⁻¹ too: the residual variance cancels)."""
    sd = np.sqrt(np.diag(cov))
    corr: np.ndarray = cov / np.outer(sd, sd)
    return corr


@dataclass(frozen=True)
class SlipFit:
    """The slip factor that scales the predicted passage lines onto the measured ones."""

    slip: Fitted  # contact.slip_factor
    ratio: float  # measured / predicted: the common factor fitted


def fit_slip(
    start_slip: float, predicted: Sequence[float], measured: Sequence[float], sigma: Sequence[float]
) -> SlipFit:
    """The slip factor from one or more ball-passage lines (frequencies or orders, each
    measured ± σ against its prediction at ``start_slip``; the line ∝ slip): weighted least
    squares through the origin, measured = r · predicted with weights 1/σ², slip = r ·
    start_slip. σ_r = (Σ p²/σ²)^(-1/2), the formal one, scaled by √(χ²/(n − 1)) when the
    points scatter more than their σ say (never scaled down). One point gives r =
    measured/predicted and σ_r = σ/predicted."""
    if not predicted:
        raise AnalysisError("slip fit needs at least one log")
    p, f = np.asarray(predicted, float), np.asarray(measured, float)
    w = 1.0 / np.asarray(sigma, float) ** 2
    ratio = float(np.sum(w * p * f) / np.sum(w * p * p))
    sigma_r = math.sqrt(1.0 / float(np.sum(w * p * p)))
    if p.size > 1:
        chi2 = float(np.sum(w * (f - ratio * p) ** 2)) / (p.size - 1)
        sigma_r *= math.sqrt(max(chi2, 1.0))
    return SlipFit(Fitted(SLIP_KEY, ratio * start_slip, sigma_r * start_slip, start_slip), ratio)
