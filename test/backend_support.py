# SPDX-License-Identifier: Apache-2.0
"""Test support: the compiled fast backend against the reference, the comparison every
imperfection's solver tests make (to a stated relative tolerance, never bit for bit: another
CPU or the kernels' reassociation gives other last bits)."""

from __future__ import annotations

import numpy as np

from ballscrew_ros.model.build import Model
from ballscrew_ros.model.contact import BallFrames, ball_frames, contact_state
from ballscrew_ros.solvers.fast import FastBackend
from ballscrew_ros.solvers.newmark import IntegratorState

#: fast against reference, relative to the largest entry
REL = 1e-9


def assert_contact_agrees(model: Model, fast: FastBackend, q: np.ndarray, phase: float,
                          distance: float = 0.0, nut: float = 0.0,
                          frames: BallFrames | None = None, rel: float = REL) -> None:
    """F_c and K_t of the compiled kernels equal contact.contact_state's at q, the ball phase,
    the run's nut travel and the nut's position (``frames``: the reference's, if at hand)."""
    ref = contact_state(model, frames or ball_frames(model, phase, distance, nut), q)
    force, tangent = fast.contact_force(q, phase, True, distance, nut)
    where = f"ball phase {phase}, nut at {nut} m"
    assert np.abs(force - ref.force).max() <= rel * np.abs(ref.force).max(), where
    assert np.abs(tangent - ref.tangent).max() <= rel * np.abs(ref.tangent).max(), where


def assert_states_agree(ref: IntegratorState, fast: IntegratorState, rel: float = REL) -> None:
    """q, v and a of two integrator states equal, relative to the reference's largest entry."""
    for name in ("q", "v", "a"):
        x, y = getattr(ref, name), getattr(fast, name)
        assert np.abs(y - x).max() <= rel * np.abs(x).max(), name
