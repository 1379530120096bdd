# SPDX-License-Identifier: Apache-2.0
"""The step backends a :class:`~ballscrew_ros.session.Session` advances the integrator with: the
numpy reference (MODEL.md §7) here and the compiled fast path (``solvers/fast.py``), both behind
the protocol of ``solvers/step.py`` (re-exported here for the callers), chosen by name."""

from __future__ import annotations

import numpy as np

from ballscrew_ros.model.build import N_DOF, Model
from ballscrew_ros.model.contact import ball_frames, contact_state, section_summary
from ballscrew_ros.model.dynamics import AxisMatrices
from ballscrew_ros.solvers.newmark import BlockLoad, IntegratorState, newmark_step
from ballscrew_ros.solvers.step import ContactSummary, StepBackend

__all__ = ["ContactSummary", "ReferenceBackend", "StepBackend", "make_backend"]


class ReferenceBackend:
    """The numpy reference implementation (MODEL.md §7), about 1 ms per step."""

    name = "reference"

    def __init__(self, model: Model) -> None:
        self.model = model

    def advance(self, matrices: AxisMatrices, state: IntegratorState, load: BlockLoad,
                n_steps: int, dt: float) -> tuple[IntegratorState, int]:
        iters = 0
        for _ in range(n_steps):
            state, n = newmark_step(self.model, matrices, state, load, dt)
            iters += n
        return state, iters

    def contact(self, q: np.ndarray, ball_phase: float) -> ContactSummary:
        frames = ball_frames(self.model, ball_phase)
        cs = contact_state(self.model, frames, q[:N_DOF], with_tangent=False)   # no drive DOFs
        s = section_summary(self.model, frames, cs)
        return ContactSummary(cs.force, s.loaded_balls, s.axial_load, s.mean_contact_angle)


#: the integrator backends a run may name; ``auto`` (the default everywhere): fast where it
#: supports the parameters, else the reference
BACKENDS = ("auto", "fast", "reference")
DEFAULT_BACKEND = "auto"


def make_backend(model: Model, name: str) -> StepBackend:
    """``reference``, ``fast`` (numba), or ``auto``: fast where it supports the parameters."""
    if name == "reference":
        return ReferenceBackend(model)
    try:
        from ballscrew_ros.solvers.fast import FastBackend, supports
    except ImportError:
        if name == "fast":
            raise
        return ReferenceBackend(model)
    if name == "fast" or supports(model):
        return FastBackend(model, tangent_refresh=model.params.integrator.tangent_refresh)
    return ReferenceBackend(model)
