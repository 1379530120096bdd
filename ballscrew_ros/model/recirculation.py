# SPDX-License-Identifier: Apache-2.0
"""Transition sections and elastic release (MODEL.md §5, Eqs. 20–26)."""

from __future__ import annotations

import math

import numpy as np


def transition_angle(transition_length: float, lead_angle: float, pitch_radius: float) -> float:
    """φ_t = l_t cos λ / r_p  (§5)."""
    return transition_length * math.cos(lead_angle) / pitch_radius


def transition_weights(psi: np.ndarray, loaded_angle: float, transition_angle: float) -> np.ndarray:
    """w(ψ): 0 in return, linear ramp over φ_t at entry and exit, 1 in the working range [0, Φ]
    (§5).

    With φ_t = 0 the ramp vanishes: abrupt loading and unloading (w = 1 exactly on [0, Φ]).
    """
    if transition_angle <= 0.0:
        return ((psi >= 0.0) & (psi <= loaded_angle)).astype(float)
    entry = (psi + transition_angle) / transition_angle
    exit_ = (loaded_angle + transition_angle - psi) / transition_angle
    return np.clip(np.minimum(entry, exit_), 0.0, 1.0)
