# SPDX-License-Identifier: Apache-2.0
"""The imperfect screw's constants and per-step look-ups (docs/model.md "Imperfections"):
each ball's diameter deviation, carried with the ball through recirculation, the preload
that falls with the nut's travel, the screw's lead error, the grooves' waviness and the
spalls of nut, screw and balls.

Ball identity: slot i of a section at ball phase θ (θ_m plus the section's phase) holds the
ball whose place in the ball train is i − m, m = ⌊θ/Δφ⌋ the whole spacings the train has
moved since t = 0 (ψ_i = iΔφ + θ − mΔφ, kinematics.ball_angles); in a circuit of N_c balls
(loaded + return) that is ball (i − m) mod N_c. As θ passes a spacing every ball moves on one
slot and keeps its Δd; after N_c spacings the train has gone round the circuit once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballscrew_ros.params import SPALL_SURFACES, WAVINESS_SURFACES, Imperfections, ParameterError

#: metres per km (the preload-loss parameters are per km of travel)
KM = 1000.0


@dataclass(frozen=True)
class ImperfectionTables:
    """The arrays both backends read: ``deviation`` (2, N_c) the Δd of each ball of the left
    and the right section's circuit [m]; ``wear`` (2, K) the preload schedule: nut travel [m]
    and the fraction of the preload there (linear between points, held beyond the ends);
    ``lead`` (2, K) the lead-error table: position from the fixed end [m] and the cumulative
    error e there [m] (the same rule; one point at e = 0 for none); ``waviness`` (2, 3, K) the
    orders k, amplitudes a [m] and phases p [rad] of the screw groove's (0) and the nut
    grooves' (1) waviness, zero amplitudes padding the shorter (K ≥ 1); ``spalls`` (S, 9) one
    row per spall (SP_* columns, _spall_table)."""

    deviation: np.ndarray
    wear: np.ndarray
    lead: np.ndarray
    waviness: np.ndarray
    spalls: np.ndarray

    @property
    def balls_per_circuit(self) -> int:
        return int(self.deviation.shape[1])

    @property
    def scatter(self) -> bool:
        """Whether any ball's diameter deviates."""
        return bool(np.any(self.deviation != 0.0))

    @property
    def worn(self) -> bool:
        """Whether the preload differs from the given one anywhere on the schedule."""
        return bool(np.any(self.wear[1] != 1.0))

    @property
    def lead_error(self) -> bool:
        """Whether the thread is displaced anywhere along the screw."""
        return bool(np.any(self.lead[1] != 0.0))

    @property
    def wavy(self) -> tuple[bool, bool]:
        """Whether the screw groove, the nut grooves are wavy."""
        screw, nut = (bool(np.any(self.waviness[s, 1] != 0.0)) for s in range(2))
        return screw, nut

    @property
    def spalled(self) -> bool:
        """Whether any spall has a depth."""
        return bool(np.any(self.spalls[:, SP_DEPTH] > 0.0))

    @property
    def ball_spalled(self) -> bool:
        """Whether a ball has a spall (the ball in each slot is then tracked)."""
        ball = self.spalls[:, SP_SURFACE] == SPALL_SURFACES.index("ball")
        return bool(np.any(self.spalls[ball, SP_DEPTH] > 0.0))


@dataclass(frozen=True)
class SpallGeometry:
    """What places a spall (model/build.py): the lead P_h and ball radius r_b [m]; the helix's
    length per radian round the axis at the nut's and at the screw's contact radius,
    √(r² + (P_h/2π)²) with r = r_p ± r_b cos α0 [m/rad]; the middle of each section's loaded
    turns from O2 [m]; a ball's spin angle per radian of its travel round the axis, ω_b/ω_m."""

    lead: float
    ball_radius: float
    nut_arc: float
    screw_arc: float
    middle: tuple[float, float]
    spin_per_rad: float


#: the columns of a spall row: surface code (SPALL_SURFACES), D [m], L/2 [m], r_b [m], arc per
#: radian ρ [m/rad], centre [m] (nut: the spall's z from O2; screw: the axial position z_a
#: from the fixed end whose turn holds it), angle [rad] (nut, screw: the helix angle φ_c of
#: its centre, 2π z/P_h round the nut, the screw's body angle; ball: its spin per radian of
#: travel, ω_b/ω_m), section, ball number
(SP_SURFACE, SP_DEPTH, SP_HALF, SP_RADIUS, SP_ARC, SP_CENTRE, SP_ANGLE, SP_SECTION, SP_BALL) = (
    range(9)
)
N_SP = 9


def imperfection_tables(
    imp: Imperfections, n_slots: int, spall_geometry: SpallGeometry
) -> ImperfectionTables:
    """The tables of the parameters. N_c is the explicit list's length, else balls_per_circuit
    (0: the model's n_slots ball slots per section); it must be at least n_slots, or one ball
    would sit in two slots at once. σ draws N(0, σ²) for each ball of each section's circuit
    from numpy's default generator seeded with ``seed``. A ball spall's ball is one of N_c."""
    if imp.ball_diameter_deviation is not None:
        circuit = np.asarray(imp.ball_diameter_deviation, dtype=float)
        deviation = np.stack([circuit, circuit])
        where = "imperfections.ball_diameter_deviation"
    else:
        n_c = imp.balls_per_circuit or n_slots
        deviation = (
            np.random.default_rng(imp.seed).normal(0.0, imp.ball_diameter_sigma, (2, n_c))
            if imp.ball_diameter_sigma > 0.0
            else np.zeros((2, n_c))
        )
        where = "imperfections.balls_per_circuit"
    if deviation.shape[1] < n_slots:
        raise ParameterError(
            f"{where}: a circuit of {deviation.shape[1]} balls is shorter than the {n_slots} "
            f"ball slots of a section (loaded turns, transitions and one return ball each "
            f"side): give at least {n_slots} balls"
        )
    spalls = _spall_table(imp, spall_geometry)
    ball = spalls[:, SP_SURFACE] == SPALL_SURFACES.index("ball")
    if np.any(spalls[ball, SP_BALL] >= deviation.shape[1]):
        raise ParameterError(
            f"imperfections.spall_ball = {list(imp.spall_ball or ())}: a circuit has balls 0 … "
            f"{deviation.shape[1] - 1}"
        )
    return ImperfectionTables(
        deviation=deviation,
        wear=_wear_schedule(imp),
        lead=_lead_table(imp),
        waviness=_waviness_table(imp),
        spalls=spalls,
    )


def _spall_table(imp: Imperfections, geo: SpallGeometry) -> np.ndarray:
    """(S, N_SP) rows of the spall lists (params.py checks that they pair up). A nut spall
    lies on the turn through its section's middle z_m: centre z = z_m + P_h wrap(a − 2π z_m/P_h)
    /2π, so its angle round the nut is a. A screw spall at angle a on the turn through z_a is
    the screw point of helix angle φ_c = a + 2πk, k = round((−2π z_a/P_h − a)/2π): under ball
    i when 2π (z_i − z_nut)/P_h = φ_c, at z_i ≈ z_nut − z_a, i.e. at the nut's centre when
    z_nut = z_a (the screw's turn 2π z_nut/P_h follows the nut, the convention of the
    waviness, contact.ball_frames)."""
    surface = imp.spall_surface or ()
    table = np.zeros((len(surface), N_SP))
    if not surface:
        return table
    count = len(surface)
    angle = np.asarray(imp.spall_angle or [0.0] * count, dtype=float)
    section = np.asarray(imp.spall_section or [0.0] * count, dtype=float)
    table[:, SP_SURFACE] = surface
    table[:, SP_DEPTH] = imp.spall_depth or ()
    table[:, SP_HALF] = 0.5 * np.asarray(imp.spall_length, dtype=float)
    table[:, SP_RADIUS] = geo.ball_radius
    table[:, SP_SECTION] = section
    table[:, SP_BALL] = imp.spall_ball or [0.0] * count
    table[:, SP_CENTRE] = imp.spall_axial_position or [0.0] * count
    table[:, SP_ANGLE] = angle
    nut, screw, ball = (table[:, SP_SURFACE] == code for code in range(len(SPALL_SURFACES)))
    middle = np.asarray(geo.middle)[section.astype(np.int64)]
    turn = geo.lead / (2.0 * math.pi)  # P_h/2π [m/rad]
    table[nut, SP_CENTRE] = (middle + turn * wrap(angle - middle / turn))[nut]
    table[nut, SP_ANGLE] = table[nut, SP_CENTRE] / turn
    table[nut, SP_ARC] = geo.nut_arc
    table[screw, SP_ANGLE] = (
        angle + 2.0 * math.pi * np.round((-table[:, SP_CENTRE] / turn - angle) / (2.0 * math.pi))
    )[screw]
    table[screw, SP_ARC] = geo.screw_arc
    table[ball, SP_ARC] = geo.ball_radius
    table[ball, SP_ANGLE] = geo.spin_per_rad
    table[ball, SP_CENTRE] = 0.0
    return table


def wrap(angle: np.ndarray) -> np.ndarray:
    """An angle in [−π, π)."""
    wrapped: np.ndarray = np.mod(angle + math.pi, 2.0 * math.pi) - math.pi
    return wrapped


def _waviness_table(imp: Imperfections) -> np.ndarray:
    """(surface, (k, a, p), K) of the screw's and the nut's waviness lists (params.py checks
    that they pair up); an absent phase list is 0, an absent surface zero amplitudes."""
    parts = [
        [
            getattr(imp, f"{surface}_waviness_{part}") or ()
            for part in ("order", "amplitude", "phase")
        ]
        for surface in WAVINESS_SURFACES
    ]
    table = np.zeros((2, 3, max(1, *(len(order) for order, _, _ in parts))))
    for s, (order, amplitude, phase) in enumerate(parts):
        table[s, 0, : len(order)] = order
        table[s, 1, : len(amplitude)] = amplitude
        table[s, 2, : len(phase)] = phase
    return table


def _lead_table(imp: Imperfections) -> np.ndarray:
    """(position [m], e [m]) points of the lead-error table; [[0], [0]] for none."""
    if imp.lead_error_position is None or imp.lead_error is None:
        return np.zeros((2, 1))
    return np.array([imp.lead_error_position, imp.lead_error], dtype=float)


def _wear_schedule(imp: Imperfections) -> np.ndarray:
    """(travel [m], preload fraction) points: the schedule, or the rate's straight line
    f = 1 − r s/km down to 0, each shifted by the travel before the run (the run's travel
    counts from 0)."""
    start = imp.initial_travel_km * KM
    if imp.preload_schedule_km is not None and imp.preload_schedule_fraction is not None:
        km = np.asarray(imp.preload_schedule_km, dtype=float) * KM - start
        return np.stack([km, np.asarray(imp.preload_schedule_fraction, dtype=float)])
    if imp.preload_loss_per_km > 0.0:
        gone = KM / imp.preload_loss_per_km  # travel at which f reaches 0 [m]
        return np.array([[-start, gone - start], [1.0, 0.0]])
    return np.array([[0.0], [1.0]])


def preload_fraction(wear: np.ndarray, distance: float) -> float:
    """f(s): the schedule linear between its points, held beyond its ends (np.interp's rule),
    at the run's nut travel s [m]."""
    return float(np.interp(distance, wear[0], wear[1]))


def interference_scale(wear: np.ndarray, distance: float) -> float:
    """δ0(s)/δ0 = f^{2/3}: a position preload's force goes as Q0 = K δ0^{3/2} (MODEL.md §4),
    so a fraction f of the preload force is the interference δ0 f^{2/3}."""
    return float(preload_fraction(wear, distance) ** (2.0 / 3.0))


def thread_offset(lead: np.ndarray, z: np.ndarray) -> np.ndarray:
    """e(z) [m]: the screw thread's axial displacement at the positions z from the fixed end,
    linear between the table's points and held beyond its ends (np.interp's rule)."""
    offset: np.ndarray = np.interp(z, lead[0], lead[1])
    return offset


def groove_waviness(waviness: np.ndarray, surface: int, phi: np.ndarray) -> np.ndarray:
    """w(φ) = Σ_k a_k cos(k φ + p_k) [m]: how far the groove ``surface`` (0 screw, 1 nut) is
    raised toward the ball at the helix angle φ (docs/model.md "Waviness")."""
    k, a, p = waviness[surface]
    wave: np.ndarray = np.cos(np.multiply.outer(phi, k) + p) @ a
    return wave


def slot_balls(
    n_circuit: int, slot_index: np.ndarray, section_phase: float, spacing: float
) -> np.ndarray:
    """The ball in each slot i of one section: ball (i − ⌊θ/Δφ⌋) mod N_c (module doc)."""
    passed = section_phase // spacing  # m, the same floor as θ mod Δφ uses
    ball: np.ndarray = np.mod(slot_index - passed, n_circuit).astype(np.int64)
    return ball


def ball_deviation(
    deviation: np.ndarray,
    section: int,
    slot_index: np.ndarray,
    section_phase: float,
    spacing: float,
) -> np.ndarray:
    """Δd of the ball in each slot i of one section (slot_balls)."""
    picked: np.ndarray = deviation[
        section, slot_balls(deviation.shape[1], slot_index, section_phase, spacing)
    ]
    return picked


def spall_profile(depth: float, half: float, radius: float, s: np.ndarray) -> np.ndarray:
    """h(s) = min(D, r_b − √(r_b² − x²)), x = min(L/2 − |s|, r_b) clipped at 0 (h = 0 beyond
    the edges) [m]:
    how far the ball's centre drops into a spall of depth D and length L when its contact
    point is s from the spall's centre along the groove. The ball rests on the nearer edge
    (Sawalhi & Randall 2011: it rolls over the leading edge, then is lifted by the trailing
    one) or on the bottom; it bridges a short spall, dropping at most r_b − √(r_b² − L²/4).
    h is continuous, with dh/ds = 0 at the edges."""
    x = np.clip(half - np.abs(s), 0.0, radius)
    profile: np.ndarray = np.minimum(depth, radius - np.sqrt(radius * radius - x * x))
    return profile


def spall_drops(
    spalls: np.ndarray,
    lead: float,
    z_ball: np.ndarray,
    nut_position: float,
    section: np.ndarray,
    ball: np.ndarray,
    travel: np.ndarray,
) -> np.ndarray:
    """Σ h [m] of the spalls under each ball slot (docs/model.md "Spalls"), from the ball
    centre z_i from O2 [m], the nut centre's position z_nut [m], each slot's section, the ball
    in it and its travel round the axis since t = 0 (θ_m + the section's phase) [rad]. The
    contact point's distance s from a spall's centre along the groove:
    nut: s = ρ_n (2π z_i/P_h − φ_c) on the spall's section;
    screw: s = ρ_s (2π (z_i − z_nut)/P_h − φ_c);
    ball: s = r_b wrap(χ) and r_b wrap(χ − π), χ = (ω_b/ω_m) travel, on its ball."""
    drops = np.zeros(z_ball.size)
    turn = lead / (2.0 * math.pi)
    for row in spalls:
        code = SPALL_SURFACES[int(row[SP_SURFACE])]
        if code == "nut":
            on = section == row[SP_SECTION]
            s = [row[SP_ARC] * (z_ball / turn - row[SP_ANGLE])]
        elif code == "screw":
            on = np.ones(z_ball.size, dtype=bool)
            s = [row[SP_ARC] * ((z_ball - nut_position) / turn - row[SP_ANGLE])]
        else:
            on = (section == row[SP_SECTION]) & (ball == row[SP_BALL])
            spin = row[SP_ANGLE] * travel
            s = [row[SP_ARC] * wrap(spin), row[SP_ARC] * wrap(spin - math.pi)]
        for distance in s:
            drops += np.where(
                on, spall_profile(row[SP_DEPTH], row[SP_HALF], row[SP_RADIUS], distance), 0.0
            )
    return drops


def wear_distance(ball_phase_step: float, metres_per_rad: float) -> float:
    """|Δs| = |Δθ_m| / (ω_m per m/s of feed): the nut's travel over a step, of either sense."""
    return math.fabs(ball_phase_step) * metres_per_rad
