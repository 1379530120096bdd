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
    """Undamped natural frequencies ω [rad/s] (ascending) and mass-normalised shapes (8, n)."""

    omega: np.ndarray
    shapes: np.ndarray

    def dominant_index(self, dof: int) -> int:
        """Index of the mode with the largest share of kinetic energy in one DOF (2 = z_w)."""
        return int(np.argmax(np.abs(self.shapes[dof])))

    def dominant(self, dof: int) -> float:
        """ω of that mode [rad/s]."""
        return float(self.omega[self.dominant_index(dof)])


def linear_modes(model: Model, matrices: AxisMatrices, q: np.ndarray,
                 ball_phase: float = 0.0) -> Modes:
    """Modes of the model linearised at q (the contact tangent K_t plus the shaft K_s)."""
    act = model.active
    tangent = contact_state(model, ball_frames(model, ball_phase), q).tangent
    k = (np.diag(matrices.stiffness) + tangent)[np.ix_(act, act)]
    m = np.diag(matrices.mass[act])
    w2, vec = scipy.linalg.eigh(0.5 * (k + k.T), m)
    shapes = np.zeros((N_DOF, w2.size))
    shapes[act] = vec * np.sqrt(matrices.mass[act])[:, None]   # energy-share weighting
    return Modes(omega=np.sqrt(np.maximum(w2, 0.0)), shapes=shapes)
