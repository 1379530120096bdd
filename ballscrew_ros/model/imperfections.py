# SPDX-License-Identifier: Apache-2.0
"""The imperfect screw's constants and per-step look-ups (docs/model.md "Imperfections"):
each ball's diameter deviation, carried with the ball through recirculation, the preload
that falls with the nut's travel, the screw's lead error and the grooves' waviness.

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

from ballscrew_ros.params import WAVINESS_SURFACES, Imperfections, ParameterError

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
    grooves' (1) waviness, zero amplitudes padding the shorter (K ≥ 1)."""

    deviation: np.ndarray
    wear: np.ndarray
    lead: np.ndarray
    waviness: np.ndarray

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


def imperfection_tables(imp: Imperfections, n_slots: int) -> ImperfectionTables:
    """The tables of the parameters. N_c is the explicit list's length, else balls_per_circuit
    (0: the model's n_slots ball slots per section); it must be at least n_slots, or one ball
    would sit in two slots at once. σ draws N(0, σ²) for each ball of each section's circuit
    from numpy's default generator seeded with ``seed``."""
    if imp.ball_diameter_deviation is not None:
        circuit = np.asarray(imp.ball_diameter_deviation, dtype=float)
        deviation = np.stack([circuit, circuit])
        where = "imperfections.ball_diameter_deviation"
    else:
        n_c = imp.balls_per_circuit or n_slots
        deviation = (np.random.default_rng(imp.seed).normal(0.0, imp.ball_diameter_sigma,
                                                             (2, n_c))
                     if imp.ball_diameter_sigma > 0.0 else np.zeros((2, n_c)))
        where = "imperfections.balls_per_circuit"
    if deviation.shape[1] < n_slots:
        raise ParameterError(
            f"{where}: a circuit of {deviation.shape[1]} balls is shorter than the {n_slots} "
            f"ball slots of a section (loaded turns, transitions and one return ball each "
            f"side): give at least {n_slots} balls")
    return ImperfectionTables(deviation=deviation, wear=_wear_schedule(imp),
                              lead=_lead_table(imp), waviness=_waviness_table(imp))


def _waviness_table(imp: Imperfections) -> np.ndarray:
    """(surface, (k, a, p), K) of the screw's and the nut's waviness lists (params.py checks
    that they pair up); an absent phase list is 0, an absent surface zero amplitudes."""
    parts = [[getattr(imp, f"{surface}_waviness_{part}") or () for part in
              ("order", "amplitude", "phase")] for surface in WAVINESS_SURFACES]
    table = np.zeros((2, 3, max(1, *(len(order) for order, _, _ in parts))))
    for s, (order, amplitude, phase) in enumerate(parts):
        table[s, 0, :len(order)] = order
        table[s, 1, :len(amplitude)] = amplitude
        table[s, 2, :len(phase)] = phase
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
        gone = KM / imp.preload_loss_per_km               # travel at which f reaches 0 [m]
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


def ball_deviation(deviation: np.ndarray, section: int, slot_index: np.ndarray,
                   section_phase: float, spacing: float) -> np.ndarray:
    """Δd of the ball in each slot i of one section: ball (i − ⌊θ/Δφ⌋) mod N_c (module doc)."""
    passed = section_phase // spacing                    # m, the same floor as θ mod Δφ uses
    ball = np.mod(slot_index - passed, deviation.shape[1]).astype(np.int64)
    picked: np.ndarray = deviation[section, ball]
    return picked


def wear_distance(ball_phase_step: float, metres_per_rad: float) -> float:
    """|Δs| = |Δθ_m| / (ω_m per m/s of feed): the nut's travel over a step, of either sense."""
    return math.fabs(ball_phase_step) * metres_per_rad
