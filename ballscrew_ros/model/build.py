# SPDX-License-Identifier: Apache-2.0
"""Derived constants of the model (MODEL.md §1 'Derived values'), computed once from the
parameters."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TypedDict

import numpy as np

from ballscrew_ros.model import hertz, kinematics, recirculation, shaft
from ballscrew_ros.model.drive import DRIVE_DOF_NAMES, DriveConstants, drive_constants
from ballscrew_ros.model.imperfections import (
    ImperfectionTables,
    SpallGeometry,
    imperfection_tables,
    preload_fraction,
)
from ballscrew_ros.params import ModelParams, ParameterError

#: contact pressure of the static load rating (ISO 76 / ISO 3408-5: a permanent deformation of
#: 1e-4 of the ball diameter) [Pa]; beyond it the elastic Hertz model no longer holds
STATIC_RATING_PRESSURE = 4.2e9

#: DOF order of q (MODEL.md §2); drive.model = servo appends model.drive.DRIVE_DOF_NAMES.
DOF_NAMES = ("x_w", "y_w", "z_w", "x_s", "y_s", "z_s", "theta_x", "theta_y")
N_DOF = 8  # the DOFs of the contact model (q's length in kinematic mode)


@dataclass(frozen=True)
class Model:
    """Everything the equations need, in SI units, derived once from :class:`ModelParams`."""

    params: ModelParams
    lead_angle: float  # λ [rad]
    spacing: float  # Δφ [rad]
    loaded_angle: float  # Φ = 2π n_c [rad]
    n_int: int  # N_int = floor(Φ/Δφ)
    remaining_angle: float  # φ_r = Φ − N_int Δφ [rad]
    transition_angle: float  # φ_t [rad]
    ball_index: np.ndarray  # i = i_min … i_max (one section)
    section_sign: np.ndarray  # s_η per ball slot, both sections: +1 (L), −1 (R)
    section_start: np.ndarray  # z_η0 per ball slot [m]
    section_phase: np.ndarray  # phase offset added to θ_m per ball slot [rad]
    a0: float  # A0 = r_s + r_n − 2 r_b [m]
    k_screw: float  # K_s [N/m^1.5]
    k_nut: float  # K_n
    kappa_screw: float
    kappa_nut: float
    k_hertz: float  # K = s_K (K_s^{-2/3} + K_n^{-2/3})^{-3/2}, scaled
    preload_force: float  # F_p [N], given or from the interference
    q0: float  # Q0 = F_p / (N sin α0 cos λ) [N]
    delta0: float  # δ0 = (Q0/K)^{2/3} [m], given or from the force
    max_ball_load: float  # Q at which p_max reaches STATIC_RATING_PRESSURE [N]
    section: shaft.ShaftSection
    mass_table: shaft.ShaftMassTable
    active: np.ndarray  # bool per DOF: which DOFs move (single-DOF switch)
    drive: DriveConstants | None  # the drive DOFs' constants (drive.model = servo), else None
    imperfections: ImperfectionTables  # each ball's Δd, the preload schedule (all off: perfect)
    metres_per_rad: float  # nut travel per radian of θ_m, 1/(ω_m per m/s of feed) [m]

    @property
    def preload_form(self) -> str:
        """The form the preload was given in (the other follows from it, §4): ``interference``
        (δ0) or ``axial_preload`` (F_p)."""
        return "interference" if self.params.preload.interference is not None else "axial_preload"

    @property
    def n_dof(self) -> int:
        """Length of q: N_DOF, plus the two drive DOFs in servo mode."""
        return N_DOF if self.drive is None else N_DOF + len(DRIVE_DOF_NAMES)

    @property
    def dof_names(self) -> tuple[str, ...]:
        return DOF_NAMES if self.drive is None else DOF_NAMES + DRIVE_DOF_NAMES

    @property
    def n_slots(self) -> int:
        """Ball slots per section (i_max − i_min + 1)."""
        return int(self.ball_index.size)

    def ball_passage_hz(self, feed_velocity: float) -> float:
        """f_bp = |ω_m| / Δφ for a worktable feed [m/s]  (§3)."""
        return abs(self.ball_centre_speed(feed_velocity)) / self.spacing

    def ball_centre_speed(self, feed_velocity: float) -> float:
        """ω_m for a worktable feed [m/s]  (Eq. 2)."""
        g = self.params.geometry
        omega_s = kinematics.screw_speed(feed_velocity, g.lead)
        return kinematics.ball_centre_speed(
            omega_s, g.pitch_radius, g.ball_radius, g.alpha0, self.params.contact.slip_factor
        )


def preload_share(
    params: ModelParams, k_hertz: float, lead_angle: float
) -> tuple[float, float, float]:
    """(F_p, Q0, δ0) of the position preload from whichever form the parameters give:
    force: Q0 = F_p / (N sin α0 cos λ), δ0 = (Q0/K)^{2/3}; interference: Q0 = K δ0^{3/2},
    F_p = N sin α0 cos λ Q0  (MODEL.md §4; the interference form is beyond it)."""
    g, pre = params.geometry, params.preload
    share = g.balls_per_section * math.sin(g.alpha0) * math.cos(lead_angle)
    if pre.interference is not None:
        q0 = k_hertz * pre.interference**1.5
        return share * q0, q0, pre.interference
    assert pre.axial_preload is not None  # params.py: exactly one form is given
    q0 = pre.axial_preload / share
    return pre.axial_preload, q0, (q0 / k_hertz) ** (2.0 / 3.0)


def check_physical(model: Model) -> None:
    """ParameterError naming the key when the parameters describe no screw the model can run:
    check_ball_count, then check_preload_capacity. (Checks for a run, Session; a fit may build
    models beyond them while it brackets a value.)"""
    check_ball_count(model)
    check_preload_capacity(model)


def check_ball_count(model: Model) -> None:
    """The preload's ball count N is what the loaded turns hold: at most the N_int = ⌊Φ/Δφ⌋
    balls that fit (one more for rounding), at least every other one (spacer balls)."""
    n, fit = model.params.geometry.balls_per_section, model.n_int
    if not math.ceil(fit / 2) <= n <= fit + 1:
        raise ParameterError(
            f"geometry.balls_per_section = {n}: the loaded turns (geometry.loaded_turns, lead, "
            f"pitch_radius, ball_radius) hold N_int = {fit} balls per section; a nut carries "
            f"from {math.ceil(fit / 2)} (a spacer ball between each two) to {fit + 1}"
        )


def check_preload_capacity(model: Model) -> None:
    """The preload alone must load every ball below the static load rating (Q0 < Q at
    p_max = STATIC_RATING_PRESSURE): beyond it the elastic Hertz contact of the model no
    longer holds."""
    if model.q0 < model.max_ball_load:
        return
    params = model.params
    raise ParameterError(
        f"preload.{model.preload_form}: the preload F_p = {model.preload_force:.4g} N puts Q0 = "
        f"{model.q0:.4g} N on each of the geometry.balls_per_section = "
        f"{params.geometry.balls_per_section} balls, at or beyond the {model.max_ball_load:.4g} N "
        f"where the Hertz contact pressure reaches the static load rating's "
        f"{STATIC_RATING_PRESSURE / 1e9:g} GPa; lower the preload or give more balls"
    )


class PreloadSummary(TypedDict):
    """:func:`preload_summary`'s keys."""

    given: str  # the preload's form: "axial_preload" or "interference"
    axial_preload_n: float
    interference_um: float
    stiffness_scale: float
    fraction_at_start: float


def preload_summary(model: Model) -> PreloadSummary:
    """Both forms of the preload (the given one and the one that follows from it and the scaled
    Hertz constant): F_p [N], δ0 [µm], and the fraction of it left at the run's start after
    imperfections.initial_travel_km (1 unless the preload wears); what `ballscrew-sim static`
    prints and /diagnostics carries."""
    return {
        "given": model.preload_form,
        "axial_preload_n": model.preload_force,
        "interference_um": model.delta0 * 1e6,
        "stiffness_scale": model.params.contact.stiffness_scale,
        "fraction_at_start": preload_fraction(model.imperfections.wear, 0.0),
    }


def with_contact(model: Model, params: ModelParams) -> Model:
    """The model for ``params`` that differ from ``model.params`` at most in
    contact.stiffness_scale and the preload: K, F_p, Q0, δ0 (and the drive's preload drag)
    anew, the rest (Hertz geometry, shaft tables) kept — cheap enough for a fit's many
    evaluations."""
    for group in (
        "geometry",
        "material",
        "recirculation",
        "shaft",
        "integrator",
        "drive",
        "imperfections",
    ):
        assert getattr(params, group) == getattr(model.params, group), group
    k = params.contact.stiffness_scale * hertz.combined_constant(model.k_screw, model.k_nut)
    f_p, q0, delta0 = preload_share(params, k, model.lead_angle)
    drive = None if model.drive is None else drive_constants(params, model.lead_angle, f_p)
    return dataclasses.replace(
        model, params=params, k_hertz=k, preload_force=f_p, q0=q0, delta0=delta0, drive=drive
    )


def build_model(params: ModelParams) -> Model:
    """Derive every constant of MODEL.md §1 from the parameter tree."""
    g, mat = params.geometry, params.material
    lam = kinematics.lead_angle(g.lead, g.pitch_radius)
    dphi = kinematics.ball_spacing(g.lead, g.pitch_radius, g.ball_radius)
    big_phi = 2.0 * math.pi * g.loaded_turns
    n_int = math.floor(big_phi / dphi)
    phi_t = recirculation.transition_angle(
        params.recirculation.transition_length, lam, g.pitch_radius
    )
    i_min, i_max = kinematics.ball_index_range(big_phi, phi_t, dphi)
    index = np.arange(i_min, i_max + 1, dtype=float)
    n = index.size
    # Right section starts section_spacing_leads leads after the left one; phase_R offsets its
    # ball timing (MODEL.md §3, [C]).
    z_right = g.section_start + g.section_spacing_leads * g.lead
    screw, nut = hertz.groove_contacts(
        g.pitch_radius,
        g.ball_radius,
        g.screw_groove_radius,
        g.nut_groove_radius,
        g.alpha0,
        mat.youngs_modulus,
        mat.poisson_ratio,
        params.contact.hertz_method,
    )
    k = params.contact.stiffness_scale * hertz.combined_constant(screw.stiffness, nut.stiffness)
    f_p, q0, delta0 = preload_share(params, k, lam)
    section = shaft.shaft_section(
        params.shaft.diameter, mat.youngs_modulus, mat.density, g.screw_length
    )
    servo = params.drive.model == "servo"
    active = np.ones(N_DOF + (len(DRIVE_DOF_NAMES) if servo else 0), dtype=bool)
    if not params.shaft.deformable:
        active[:N_DOF] = False
        active[2] = True  # the paper's single-DOF axial model: z_w on the nut stiffness
    # ω_m at a unit feed (Eq. 2): the ball train's radians per metre of nut travel
    train_per_metre = kinematics.ball_centre_speed(
        kinematics.screw_speed(1.0, g.lead),
        g.pitch_radius,
        g.ball_radius,
        g.alpha0,
        params.contact.slip_factor,
    )
    return Model(
        params=params,
        lead_angle=lam,
        spacing=dphi,
        loaded_angle=big_phi,
        n_int=n_int,
        remaining_angle=big_phi - n_int * dphi,
        transition_angle=phi_t,
        ball_index=index,
        section_sign=np.concatenate([np.ones(n), -np.ones(n)]),
        section_start=np.concatenate([np.full(n, g.section_start), np.full(n, z_right)]),
        section_phase=np.concatenate([np.zeros(n), np.full(n, g.phase_right)]),
        a0=g.screw_groove_radius + g.nut_groove_radius - 2.0 * g.ball_radius,
        k_screw=screw.stiffness,
        k_nut=nut.stiffness,
        kappa_screw=screw.ellipticity,
        kappa_nut=nut.ellipticity,
        k_hertz=k,
        preload_force=f_p,
        q0=q0,
        delta0=delta0,
        max_ball_load=min(
            (STATIC_RATING_PRESSURE / c.pressure_coefficient) ** 3 for c in (screw, nut)
        ),
        section=section,
        mass_table=shaft.rayleigh_mass_table(section, params.shaft.support),
        active=active,
        drive=drive_constants(params, lam, f_p) if servo else None,
        imperfections=imperfection_tables(
            params.imperfections,
            n,
            spall_geometry(params, lam, big_phi, (g.section_start, z_right), train_per_metre),
        ),
        metres_per_rad=1.0 / train_per_metre,
    )


def spall_geometry(
    params: ModelParams,
    lead_angle: float,
    loaded_angle: float,
    section_start: tuple[float, float],
    omega_m: float,
) -> SpallGeometry:
    """The constants that place a spall (imperfections.SpallGeometry): the helix length per
    radian √(r² + (P_h/2π)²) at the contact radii r = r_p ± r_b cos α0 (nut +, screw −), each
    section's middle z_η0 + (P_h/2π) Φ/2, and ω_b/ω_m at a unit feed, ``omega_m`` the ball
    train's speed there (kinematics.ball_spin_speed; both speeds go with the feed, their ratio
    does not)."""
    g = params.geometry
    turn = g.lead / (2.0 * math.pi)
    radial = g.ball_radius * math.cos(g.alpha0)
    spin = kinematics.ball_spin_speed(
        kinematics.screw_speed(1.0, g.lead),
        omega_m,
        g.pitch_radius,
        g.ball_radius,
        g.alpha0,
        lead_angle,
    )
    left, right = (start + turn * 0.5 * loaded_angle for start in section_start)
    return SpallGeometry(
        lead=g.lead,
        ball_radius=g.ball_radius,
        nut_arc=math.hypot(g.pitch_radius + radial, turn),
        screw_arc=math.hypot(g.pitch_radius - radial, turn),
        middle=(left, right),
        spin_per_rad=spin / omega_m,
    )
