# SPDX-License-Identifier: Apache-2.0
"""Linearised modes about a static state: (K_s + K_t) φ = ω² M φ over the active DOFs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ballscrew_ros.model.build import N_DOF, Model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.dynamics import AxisMatrices


@dataclass(frozen=True)
class Modes:
    """Undamped natural frequencies ω [rad/s] (ascending), mass-normalised shapes φ (8, n;
    φᵀMφ = 1, zero on inactive DOFs) and the diagonal of M."""

    omega: np.ndarray
    shapes: np.ndarray
    mass: np.ndarray

    def energy_share(self, dof: int) -> np.ndarray:
        """Per mode, the share of its kinetic energy in one DOF: m_j φ_j² (sums to 1 over j)."""
        share: np.ndarray = self.mass[dof] * self.shapes[dof] ** 2
        return share

    def dominant_index(self, dof: int) -> int:
        """Index of the mode with the largest share of kinetic energy in one DOF (2 = z_w)."""
        return int(np.argmax(self.energy_share(dof)))

    def dominant(self, dof: int) -> float:
        """ω of that mode [rad/s]."""
        return float(self.omega[self.dominant_index(dof)])

    def damping_ratio(self, index: int, damping: np.ndarray) -> float:
        """Modal damping ζ = φᵀCφ / (2ω) of one mode (modal coupling by C neglected: fine for
        light damping)."""
        phi, omega = self.shapes[:, index], float(self.omega[index])
        return float(phi @ damping @ phi) / (2.0 * omega) if omega > 0 else 0.0


def linear_modes(
    model: Model,
    matrices: AxisMatrices,
    q: np.ndarray,
    ball_phase: float = 0.0,
    *,
    distance: float = 0.0,
    nut_position: float = 0.0,
) -> Modes:
    """Modes of the model linearised at q (the contact tangent K_t plus the shaft K_s), with
    the balls where ``ball_phase``, the travel ``distance`` [m] (the worn preload) and the nut
    centre ``nut_position`` [m from the fixed end] (the lead error, a screw spall) put them:
    the same frames as the state q was found or integrated with."""
    act = model.active
    tangent = contact_state(
        model, ball_frames(model, ball_phase, distance, nut_position), q
    ).tangent
    k = (np.diag(matrices.stiffness) + tangent)[np.ix_(act, act)]
    m = np.diag(matrices.mass[act])
    w2, vec = scipy.linalg.eigh(0.5 * (k + k.T), m)
    shapes = np.zeros((N_DOF, w2.size))
    shapes[act] = vec  # eigh: vᵀ M v = 1
    return Modes(omega=np.sqrt(np.maximum(w2, 0.0)), shapes=shapes, mass=matrices.mass.copy())
