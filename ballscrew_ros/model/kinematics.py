# SPDX-License-Identifier: Apache-2.0
"""Ball kinematics (MODEL.md §3, Eqs. 1–3): lead angle, ball spacing, ball speed and angles."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq


def lead_angle(lead: float, pitch_radius: float) -> float:
    """λ = atan(P_h / 2π r_p)  (MODEL.md §1)."""
    return math.atan(lead / (2.0 * math.pi * pitch_radius))


def ball_spacing(lead: float, pitch_radius: float, ball_radius: float) -> float:
    """Δφ of touching balls on the helix: (2 r_p sin(Δφ/2))² + (P_h Δφ/2π)² = (2 r_b)²  (§3)."""
    def chord_gap(dphi: float) -> float:
        return ((2 * pitch_radius * math.sin(dphi / 2)) ** 2
                + (lead * dphi / (2 * math.pi)) ** 2 - (2 * ball_radius) ** 2)
    return float(brentq(chord_gap, 1e-9, math.pi, xtol=1e-15, rtol=1e-15))


def screw_speed(feed_velocity: float, lead: float) -> float:
    """ω_s = 2π n / 60 with n = v_feed / P_h [rpm·60]: the screw speed for a worktable feed
    [rad/s]."""
    return 2.0 * math.pi * feed_velocity / lead


def ball_centre_speed(screw_omega: float, pitch_radius: float, ball_radius: float,
                      alpha0: float, slip_factor: float = 1.0) -> float:
    """ω_m = (ω_s/2)(1 − r_b cos α0 / r_p)  (Eq. 2), scaled by the calibrated slip factor."""
    return slip_factor * 0.5 * screw_omega * (1.0 - ball_radius * math.cos(alpha0) / pitch_radius)


def ball_index_range(loaded_angle: float, transition_angle: float,
                     spacing: float) -> tuple[int, int]:
    """i_min = −ceil(φ_t/Δφ) − 1, i_max = ceil((Φ + φ_t)/Δφ) + 1  (§3)."""
    i_min = -math.ceil(transition_angle / spacing) - 1
    i_max = math.ceil((loaded_angle + transition_angle) / spacing) + 1
    return i_min, i_max


def ball_angles(ball_phase: float, spacing: float, index: np.ndarray) -> np.ndarray:
    """ψ_i = i Δφ + mod(θ_m, Δφ)  (Eq. 3 with the integrated ball phase θ_m = ∫ω_m dt)."""
    return index * spacing + ball_phase % spacing
