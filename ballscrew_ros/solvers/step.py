# SPDX-License-Identifier: Apache-2.0
"""What a step backend is: the protocol a :class:`~ballscrew_ros.session.Session` advances the
integrator through, and the contact resultants every backend reports. Its own module, so the
backends (backend.py's reference, fast.py) depend on it and not on each other."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ballscrew_ros.model.dynamics import AxisMatrices
from ballscrew_ros.solvers.newmark import BlockLoad, DriveCycles, DrivePeriod, IntegratorState


@dataclass(frozen=True)
class ContactSummary:
    """Contact resultants at one state: F_c (8,), and per section (left, right) the loaded
    balls, the axial load [N] and the mean contact angle of the loaded balls [rad]."""

    force: np.ndarray
    loaded_balls: tuple[int, int]
    axial_load: tuple[float, float]
    mean_contact_angle: tuple[float, float]


class StepBackend(Protocol):
    """Advances the integrator state; the reference (numpy) and the compiled fast path."""

    name: str

    def advance(
        self,
        matrices: AxisMatrices,
        state: IntegratorState,
        load: BlockLoad,
        n_steps: int,
        dt: float,
    ) -> tuple[IntegratorState, int]:
        """n_steps Newmark–Newton steps; the new state and the Newton iterations they took."""
        ...

    def advance_drive(
        self,
        matrices: AxisMatrices,
        state: IntegratorState,
        load: BlockLoad,
        drive: DriveCycles,
        dt: float,
    ) -> tuple[IntegratorState, DrivePeriod]:
        """Servo mode's output period: the cascade and the steps of each of its cycles."""
        ...

    def contact(
        self, q: np.ndarray, ball_phase: float, distance: float = 0.0, nut_position: float = 0.0
    ) -> ContactSummary:
        """Contact resultants at q, the ball phase θ_m, the run's nut travel (the worn
        preload) [m] and the nut centre's position from the fixed end (the lead error) [m]."""
        ...
