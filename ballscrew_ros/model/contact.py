# SPDX-License-Identifier: Apache-2.0
"""Groove-centre geometry, deformation, Hertz loads, contact angles, resultants and tangent.

MODEL.md §4 (Eqs. 4–19) and §6 (Eqs. 27–29, tangent). Every ball is handled in its own normal
plane, spanned by e_r and b: since e0_i ⊥ t and D⊥_i = P⊥ D_i, the groove-centre line d_i has no
component along the helix tangent t, so its two components (d·e_r, d·b) carry all of it. The
rows U_i = [e_rᵀ B_i; bᵀ B_i] (2×8) map q onto that plane, so

    d_i = d0_i + U_i q,  F_c = −Σ U_iᵀ Q_i n̂_i,  K_t = Σ U_iᵀ [k_n n̂n̂ᵀ + (Q/A)(I − n̂n̂ᵀ)] U_i,

which is the compact form F_c = −Σ B_iᵀ Q_i n_i and K_t = Σ (P⊥B_i)ᵀ[…](P⊥B_i) of §6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballscrew_ros.model.build import Model
from ballscrew_ros.model.imperfections import (
    ball_deviation,
    groove_waviness,
    interference_scale,
    slot_balls,
    spall_drops,
    thread_offset,
)
from ballscrew_ros.model.kinematics import ball_angles
from ballscrew_ros.model.recirculation import transition_weights


@dataclass(frozen=True)
class BallFrames:
    """What depends on the ball phase only (not on q): angles, weights, the rows U_i."""

    psi: np.ndarray  # ψ_i, both sections (left slots first) [rad]
    weight: np.ndarray  # w(ψ_i)
    rows: np.ndarray  # U_i, shape (n, 2, 8)
    d0: np.ndarray  # (A0 + δ0(s)) (cos α0, s_η sin α0) + (0, e cos λ), (n, 2) [m]
    deviation: np.ndarray  # Δd of the ball in each slot + the grooves' waviness under it
    # − the spalls' drops h [m]
    release_ref: np.ndarray  # index of the working ball whose δ scales the release (neighbour)


def ball_frames(
    model: Model, ball_phase: float, distance: float = 0.0, nut_position: float = 0.0
) -> BallFrames:
    """Ball angles (Eq. 3), local frames and groove-centre positions C_s,i (Eqs. 4–7, 10–13),
    the ball in each slot's Δd, the interference δ0(s) after the run's nut travel s [m] and
    the lead error e at each ball with the nut centre ``nut_position`` [m] from the fixed
    end, and the grooves' waviness and the spalls under each ball."""
    g = model.params.geometry
    n = model.n_slots
    phases = (ball_phase + model.section_phase[0], ball_phase + model.section_phase[n])
    psi = np.concatenate([ball_angles(phase, model.spacing, model.ball_index) for phase in phases])
    tables = model.imperfections
    deviation = np.concatenate(
        [
            ball_deviation(tables.deviation, sec, model.ball_index, phase, model.spacing)
            for sec, phase in enumerate(phases)
        ]
    )
    s = model.section_sign
    c_psi, s_psi = np.cos(psi), np.sin(psi)
    c_lam, s_lam = math.cos(model.lead_angle), math.sin(model.lead_angle)
    c_a0, s_a0 = math.cos(g.alpha0), math.sin(g.alpha0)
    e_r = np.stack([c_psi, s_psi, np.zeros_like(psi)], axis=1)
    b = np.stack([s_lam * s_psi, -s_lam * c_psi, np.full_like(psi, c_lam)], axis=1)
    # Screw-groove centre C_s,i = c_i + (r_s − r_b) e0_i, from O2  (Eqs. 4–7)
    z_ball = model.section_start + g.lead * psi / (2.0 * math.pi)
    e0 = c_a0 * e_r + (s * s_a0)[:, None] * b
    centre = g.pitch_radius * e_r + np.stack([0 * psi, 0 * psi, z_ball], axis=1)
    c_s = centre + (g.screw_groove_radius - g.ball_radius) * e0
    x, y, z = c_s[:, 0], c_s[:, 1], c_s[:, 2]
    rows = np.empty((psi.size, 2, 8))
    for a, e in enumerate((e_r, b)):
        # eᵀ B_i = [−eᵀ, eᵀ, eᵀ G_i],  G_i = [[0, Z], [−Z, 0], [Y, −X]]  (Eqs. 10–13)
        rows[:, a, 0:3] = -e
        rows[:, a, 3:6] = e
        rows[:, a, 6] = -z * e[:, 1] + y * e[:, 2]
        rows[:, a, 7] = z * e[:, 0] - x * e[:, 2]
    radius0 = model.a0 + model.delta0 * interference_scale(tables.wear, distance)
    d0 = np.stack([np.full_like(psi, radius0 * c_a0), radius0 * s * s_a0], axis=1)
    if tables.lead_error:
        # the screw groove displaced by e(z) e_z: D_i += e e_z, whose part ⊥ t is e cos λ b
        d0[:, 1] += thread_offset(tables.lead, nut_position + z_ball) * c_lam
    screw_wavy, nut_wavy = tables.wavy
    if screw_wavy:
        # the screw groove under ball i: its angle about the axis 2π z_i/P_h less the
        # screw's turn θ_s = 2π z_nut/P_h (balls pass a screw point at |ω_s − ω_m|)
        deviation = deviation + groove_waviness(
            tables.waviness, 0, 2.0 * math.pi * (z_ball - nut_position) / g.lead
        )
    if nut_wavy:
        # the nut groove under ball i at its angle about the axis, 2π z_i/P_h
        deviation = deviation + groove_waviness(tables.waviness, 1, 2.0 * math.pi * z_ball / g.lead)
    if tables.spalled:
        # δ_i −= h of every spall under the ball (docs/model.md "Spalls")
        sections = np.repeat([0, 1], n)
        balls = np.concatenate(
            [
                slot_balls(tables.balls_per_circuit, model.ball_index, phase, model.spacing)
                for phase in phases
            ]
        )
        deviation = deviation - spall_drops(
            tables.spalls, g.lead, z_ball, nut_position, sections, balls, np.repeat(phases, n)
        )
    weight = transition_weights(psi, model.loaded_angle, model.transition_angle)
    return BallFrames(
        psi=psi,
        weight=weight,
        rows=rows,
        d0=d0,
        deviation=deviation,
        release_ref=_release_reference(psi, model.loaded_angle, n),
    )


def _release_reference(psi: np.ndarray, loaded_angle: float, n: int) -> np.ndarray:
    """For each ball, the first (entry side) or last (exit side) working ball of its section."""
    ref = np.arange(psi.size)
    for start in (0, n):
        sec = slice(start, start + n)
        working = np.flatnonzero((psi[sec] >= 0.0) & (psi[sec] <= loaded_angle)) + start
        ref[sec] = np.where(
            psi[sec] < 0.0, working[0], np.where(psi[sec] > loaded_angle, working[-1], ref[sec])
        )
    return ref


@dataclass(frozen=True)
class ContactState:
    """Per-ball contact quantities at one q, and the resultants on the 8 DOFs."""

    approach: np.ndarray  # δ_i = A_i − A0 [m]
    effective: np.ndarray  # w δ_i (own) or δ_i − (1 − w) δ_ref (neighbour) [m]
    load: np.ndarray  # Q_i [N]
    normal: np.ndarray  # n̂_i = (cos α_i, s_η sin α_i) in (e_r, b), shape (n, 2)
    contact_angle: np.ndarray  # α_i [rad]
    force: np.ndarray  # F_c (8,) [N, N·m]
    tangent: np.ndarray | None  # K_t = −∂F_c/∂q (8, 8)


def contact_state(
    model: Model, frames: BallFrames, q: np.ndarray, with_tangent: bool = True
) -> ContactState:
    """Deformation, Hertz load with contact loss, contact angle, F_c and K_t
    (Eqs. 14–19, 27–29)."""
    d = frames.d0 + frames.rows @ q  # d_i = (A0 + δ0) e0_i + D⊥_i  (Eq. 14)
    big_a = np.hypot(d[:, 0], d[:, 1])  # A_i = |d_i|  (Eq. 15)
    normal = d / big_a[:, None]
    # δ_i = A_i − A0 (Eq. 16) + Δd_i: a ball Δd larger closes each contact by Δd/2
    delta = big_a - model.a0 + frames.deviation
    w = frames.weight
    neighbour = model.params.recirculation.release == "neighbour"
    eff = delta - (1.0 - w) * delta[frames.release_ref] if neighbour else w * delta
    eff_pos = np.maximum(eff, 0.0)
    k = model.k_hertz
    load = k * eff_pos**1.5  # Q_i = K [w δ_i]_+^{3/2}  (Eq. 17)
    s = model.section_sign
    alpha = np.arctan2(s * d[:, 1], d[:, 0])  # α_i  (Eqs. 18–19)
    f2 = load[:, None] * normal
    force = -np.einsum("kai,ka->i", frames.rows, f2)  # F_c = −Σ U_iᵀ Q_i n̂_i  (Eqs. 27–29)
    tangent = None
    if with_tangent:
        dq_de = 1.5 * k * np.sqrt(eff_pos)  # ∂Q/∂(effective δ)
        k_n = dq_de if neighbour else dq_de * w  # k_n = 1.5 K w^{3/2} δ^{1/2}
        nn = normal[:, :, None] * normal[:, None, :]
        h = k_n[:, None, None] * nn + (load / big_a)[:, None, None] * (np.eye(2) - nn)
        tangent = np.einsum("kai,kab,kbj->ij", frames.rows, h, frames.rows)
        if neighbour:
            # the release term −(1 − w) δ_ref couples ball i to its reference ball
            ref = frames.release_ref
            left = np.einsum("kai,ka->ki", frames.rows, normal)
            tangent -= np.einsum("ki,k,kj->ij", left, dq_de * (1.0 - w), left[ref])
    return ContactState(
        approach=delta,
        effective=eff,
        load=load,
        normal=normal,
        contact_angle=alpha,
        force=force,
        tangent=tangent,
    )


@dataclass(frozen=True)
class SectionSummary:
    """Per nut section (left, right): loaded balls, axial load [N], mean loaded contact angle
    [rad] — α0 for a section with no loaded ball (a finite number for every output)."""

    loaded_balls: tuple[int, int]
    axial_load: tuple[float, float]
    mean_contact_angle: tuple[float, float]


def section_summary(model: Model, frames: BallFrames, state: ContactState) -> SectionSummary:
    """Loaded balls, |Σ Q_z,i| (Q_z,i = Q_i s_η sin α_i cos λ, Eq. 29) and mean α of the loaded
    balls per section; an unloaded section reports the nominal angle α0 (its balls rest at α0
    when they touch again)."""
    n = model.n_slots
    c_lam = math.cos(model.lead_angle)
    out: dict[str, list[float]] = {"n": [], "fz": [], "alpha": []}
    for sec in (slice(0, n), slice(n, 2 * n)):
        loaded = state.load[sec] > 0.0
        out["n"].append(int(loaded.sum()))
        out["fz"].append(abs(float(np.sum(state.load[sec] * state.normal[sec, 1] * c_lam))))
        out["alpha"].append(
            float(state.contact_angle[sec][loaded].mean())
            if loaded.any()
            else model.params.geometry.alpha0
        )
    return SectionSummary(tuple(out["n"]), tuple(out["fz"]), tuple(out["alpha"]))  # type: ignore[arg-type]
