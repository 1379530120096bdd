# SPDX-License-Identifier: Apache-2.0
"""What every fit gives: a value ± 1σ (:class:`Fitted`), and the one slip fit, which the
calibration (several logs at several feeds) and the twin (one run's envelope order) share."""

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
