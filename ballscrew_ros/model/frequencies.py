# SPDX-License-Identifier: Apache-2.0
"""The characteristic frequencies of the ball screw at an operating point (MODEL.md §3): the
lines a defect or an imperfection of screw, nut or ball puts into the vibration, the ball
screw's counterpart of a rolling bearing's BPFO / BPFI / BSF / FTF.

The screw plays the rotating inner ring, the nut the fixed outer ring, the balls of a loaded
section the rolling elements (pitch diameter 2 r_p, ball diameter 2 r_b, contact angle α0).
All frequencies are magnitudes [Hz]: the same for either sense of rotation."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

from ballscrew_ros.model import kinematics

if TYPE_CHECKING:
    from ballscrew_ros.model.build import Model


@dataclass(frozen=True)
class CharacteristicFrequencies:
    """The lines of one operating point [Hz]."""

    screw_hz: float  # f_s, screw rotation
    train_hz: float  # f_c, ball train (cage-like): the ball centres about the axis
    nut_passage_hz: float  # balls passing a fixed point of the nut groove (= f_bp)
    screw_passage_hz: float  # balls passing a point of the screw groove
    ball_spin_hz: float  # f_b, a ball's rotation about its own axis, in the ball train
    twice_spin_hz: float  # 2 f_b: a ball defect meets screw and nut once per turn each

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


#: what each line is, for reports (field name → label)
LABELS = {
    "screw_hz": "screw rotation f_s",
    "train_hz": "ball train f_c",
    "nut_passage_hz": "ball passage over a nut point",
    "screw_passage_hz": "ball passage over a screw point",
    "ball_spin_hz": "ball spin f_b",
    "twice_spin_hz": "twice ball spin 2 f_b",
}


def characteristic_frequencies(model: Model, feed_velocity: float) -> CharacteristicFrequencies:
    """The lines at a worktable feed [m/s] (units.feed_from_rpm converts a screw speed)."""
    g = model.params.geometry
    omega_s = kinematics.screw_speed(feed_velocity, g.lead)  # ω_s = 2π v / P_h
    omega_m = model.ball_centre_speed(feed_velocity)  # ω_m, Eq. 2 with the slip
    per_turn = 2.0 * math.pi / model.spacing  # ball slots per turn, 2π/Δφ
    spin = abs(
        kinematics.ball_spin_speed(
            omega_s, omega_m, g.pitch_radius, g.ball_radius, g.alpha0, model.lead_angle
        )
    ) / (2.0 * math.pi)
    return CharacteristicFrequencies(
        screw_hz=abs(omega_s) / (2.0 * math.pi),  # f_s = ω_s / 2π
        train_hz=abs(omega_m) / (2.0 * math.pi),  # f_c = ω_m / 2π
        nut_passage_hz=model.ball_passage_hz(feed_velocity),  # f_bp = |ω_m| / Δφ
        # relative rate of the screw groove and the ball train: |ω_s − ω_m| / Δφ
        screw_passage_hz=abs(omega_s - omega_m) / (2.0 * math.pi) * per_turn,
        ball_spin_hz=spin,  # f_b = |ω_b| / 2π
        twice_spin_hz=2.0 * spin,
    )  # 2 f_b
