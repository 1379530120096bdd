# SPDX-License-Identifier: Apache-2.0
"""Hertz point-contact constants of the ball–groove contacts (MODEL.md §4)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq
from scipy.special import ellipe, ellipk


@dataclass(frozen=True)
class HertzContact:
    """One contact: load–approach constant K_j [N/m^1.5], ellipticity κ and the pressure
    coefficient c_p [Pa/N^(1/3)] of p_max = c_p Q^{1/3}."""

    stiffness: float
    ellipticity: float
    pressure_coefficient: float


def _ellipse_exact(alpha_r: float) -> tuple[float, float, float]:
    """κ, 𝓔, 𝓕 from α_r = (κ² E(e) − K(e)) / (K(e) − E(e)), e² = 1 − 1/κ² (complete integrals)."""

    def mismatch(kappa: float) -> float:
        m = 1.0 - 1.0 / kappa**2  # scipy's parameter m = e²
        k_e, e_e = ellipk(m), ellipe(m)
        return float((kappa**2 * e_e - k_e) / (k_e - e_e) - alpha_r)

    kappa = float(brentq(mismatch, 1.0 + 1e-9, 1e3, xtol=1e-14, rtol=1e-14))
    m = 1.0 - 1.0 / kappa**2
    e_int, k_int = float(ellipe(m)), float(ellipk(m))
    return kappa, e_int, k_int


def _ellipse_hamrock_brewe(alpha_r: float) -> tuple[float, float, float]:
    """κ = 1.0339 α_r^0.636, 𝓔 = 1.0003 + 0.5968/α_r, 𝓕 = 1.5277 + 0.6023 ln α_r (Hamrock–Brewe)."""
    return (1.0339 * alpha_r**0.636, 1.0003 + 0.5968 / alpha_r, 1.5277 + 0.6023 * math.log(alpha_r))


def contact_constant(
    rho_x: float, rho_y: float, youngs_modulus: float, poisson_ratio: float, method: str
) -> HertzContact:
    """K_j = π κ E' √(2𝓔R/9) / 𝓕^{3/2}, from δ_j = 𝓕[(9/(2𝓔R))(Q/(πκE'))²]^{1/3}  (§4)."""
    r_x, r_y = 1.0 / rho_x, 1.0 / rho_y
    big_r = 1.0 / (rho_x + rho_y)
    alpha_r = r_y / r_x
    e_prime = youngs_modulus / (1.0 - poisson_ratio**2)
    ellipse = _ellipse_exact if method == "exact" else _ellipse_hamrock_brewe
    kappa, e_int, f_int = ellipse(alpha_r)
    k = math.pi * kappa * e_prime * math.sqrt(2.0 * e_int * big_r / 9.0) / f_int**1.5
    # p_max = 3Q/(2πab), a = (6κ²𝓔QR/πE')^{1/3}, b = (6𝓔QR/πκE')^{1/3}  (Hamrock & Dowson)
    c_p = (
        1.5
        / math.pi
        * (math.pi * e_prime / (6.0 * e_int * big_r)) ** (2.0 / 3.0)
        / kappa ** (1.0 / 3.0)
    )
    return HertzContact(stiffness=k, ellipticity=kappa, pressure_coefficient=c_p)


def groove_contacts(
    pitch_radius: float,
    ball_radius: float,
    screw_groove_radius: float,
    nut_groove_radius: float,
    alpha0: float,
    youngs_modulus: float,
    poisson_ratio: float,
    method: str,
) -> tuple[HertzContact, HertzContact]:
    """Screw-side and nut-side contacts:
    ρ_x = 1/r_b ± cos α0/(r_p ∓ r_b cos α0), ρ_y = 1/r_b − 1/r_g."""
    c = math.cos(alpha0)
    rho_x_screw = 1.0 / ball_radius + c / (pitch_radius - ball_radius * c)
    rho_x_nut = 1.0 / ball_radius - c / (pitch_radius + ball_radius * c)
    screw = contact_constant(
        rho_x_screw,
        1.0 / ball_radius - 1.0 / screw_groove_radius,
        youngs_modulus,
        poisson_ratio,
        method,
    )
    nut = contact_constant(
        rho_x_nut,
        1.0 / ball_radius - 1.0 / nut_groove_radius,
        youngs_modulus,
        poisson_ratio,
        method,
    )
    return screw, nut


def combined_constant(k_screw: float, k_nut: float) -> float:
    """K = (K_s^{−2/3} + K_n^{−2/3})^{−3/2}: the two contacts of one ball in series  (§4)."""
    return float((k_screw ** (-2.0 / 3.0) + k_nut ** (-2.0 / 3.0)) ** -1.5)
