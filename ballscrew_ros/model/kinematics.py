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
        return (
            (2 * pitch_radius * math.sin(dphi / 2)) ** 2
            + (lead * dphi / (2 * math.pi)) ** 2
            - (2 * ball_radius) ** 2
        )

    return float(brentq(chord_gap, 1e-9, math.pi, xtol=1e-15, rtol=1e-15))


def screw_speed(feed_velocity: float, lead: float) -> float:
    """ω_s = 2π n / 60 with n = v_feed / P_h [rpm·60]: the screw speed for a worktable feed
    [rad/s]."""
    return 2.0 * math.pi * feed_velocity / lead


def ball_centre_speed(
    screw_omega: float,
    pitch_radius: float,
    ball_radius: float,
    alpha0: float,
    slip_factor: float = 1.0,
) -> float:
    """ω_m = (ω_s/2)(1 − r_b cos α0 / r_p)  (Eq. 2), scaled by the calibrated slip factor."""
    return slip_factor * 0.5 * screw_omega * (1.0 - ball_radius * math.cos(alpha0) / pitch_radius)


def ball_index_range(
    loaded_angle: float, transition_angle: float, spacing: float
) -> tuple[int, int]:
    """i_min = −ceil(φ_t/Δφ) − 1, i_max = ceil((Φ + φ_t)/Δφ) + 1  (§3)."""
    i_min = -math.ceil(transition_angle / spacing) - 1
    i_max = math.ceil((loaded_angle + transition_angle) / spacing) + 1
    return i_min, i_max


def ball_angles(ball_phase: float, spacing: float, index: np.ndarray) -> np.ndarray:
    """ψ_i = i Δφ + mod(θ_m, Δφ)  (Eq. 3 with the integrated ball phase θ_m = ∫ω_m dt)."""
    return index * spacing + ball_phase % spacing


def ball_spin_speed(
    screw_omega: float,
    train_omega: float,
    pitch_radius: float,
    ball_radius: float,
    alpha0: float,
    lead_angle: float,
) -> float:
    """ω_b [rad/s], a ball's rotation relative to the ball train, about the axis normal to its
    contact line and to the helix tangent.

    In the ball train's frame (a screw motion of rate ω_m and lead P_h) the screw groove moves
    along the helix tangent at (ω_s − ω_m) h_c at the screw contact and the nut groove at
    −ω_m h_n at the nut contact, with h_{c,n} = r_p/cos λ ∓ r_b cos α0 cos λ the tangential
    lever of a screw motion at the contact radius r_p ∓ r_b cos α0. A ball that slides equally
    at both contacts (a lag of the ball train is a translation of the ball, the same slip at
    either) spins at the mean of the two rolling rates:
        ω_b = [(ω_s − ω_m) h_c + ω_m h_n] / (2 r_b).
    With pure rolling and λ → 0 this is the bearing's ball spin (D/2d) ω_s (1 − (d cos α/D)²),
    D = 2 r_p, d = 2 r_b (Harris & Kotzalas, Rolling Bearing Analysis, 2007)."""
    radial = ball_radius * math.cos(alpha0) * math.cos(lead_angle)
    helix = pitch_radius / math.cos(lead_angle)
    h_screw, h_nut = helix - radial, helix + radial  # h_c, h_n
    return ((screw_omega - train_omega) * h_screw + train_omega * h_nut) / (2.0 * ball_radius)
