# SPDX-License-Identifier: Apache-2.0
"""The step backends a :class:`~ballscrew_ros.session.Session` advances the integrator with: the
numpy reference (MODEL.md §7) here and the compiled fast path (``solvers/fast.py``), both behind
the protocol of ``solvers/step.py`` (re-exported here for the callers), chosen by name."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ballscrew_ros.axis.cascade import cascade_cycle
from ballscrew_ros.model.build import N_DOF, Model
from ballscrew_ros.model.contact import ball_frames, contact_state, section_summary
from ballscrew_ros.model.drive import MOTOR
from ballscrew_ros.model.dynamics import AxisMatrices
from ballscrew_ros.solvers.newmark import (
    BlockLoad,
    DriveCycles,
    DrivePeriod,
    IntegratorState,
    newmark_step,
)
from ballscrew_ros.solvers.step import ContactSummary, StepBackend

__all__ = ["ContactSummary", "ReferenceBackend", "StepBackend", "make_backend"]


class ReferenceBackend:
    """The numpy reference implementation (MODEL.md §7), about 1 ms per step."""

    name = "reference"

    def __init__(self, model: Model) -> None:
        self.model = model

    def advance(
        self,
        matrices: AxisMatrices,
        state: IntegratorState,
        load: BlockLoad,
        n_steps: int,
        dt: float,
    ) -> tuple[IntegratorState, int]:
        iters = 0
        for _ in range(n_steps):
            state, n = newmark_step(self.model, matrices, state, load, dt)
            iters += n
        return state, iters

    def advance_drive(
        self,
        matrices: AxisMatrices,
        state: IntegratorState,
        load: BlockLoad,
        drive: DriveCycles,
        dt: float,
    ) -> tuple[IntegratorState, DrivePeriod]:
        return drive_cycles(self, matrices, state, load, drive, dt)

    def contact(
        self, q: np.ndarray, ball_phase: float, distance: float = 0.0, nut_position: float = 0.0
    ) -> ContactSummary:
        frames = ball_frames(self.model, ball_phase, distance, nut_position)
        cs = contact_state(self.model, frames, q[:N_DOF], with_tangent=False)  # no drive DOFs
        s = section_summary(self.model, frames, cs)
        return ContactSummary(cs.force, s.loaded_balls, s.axial_load, s.mean_contact_angle)


#: the integrator backends a run may name; ``auto`` (the default everywhere): fast where it
#: supports the parameters, else the reference
BACKENDS = ("auto", "fast", "reference")
DEFAULT_BACKEND = "auto"


def drive_cycles(
    backend: StepBackend,
    matrices: AxisMatrices,
    state: IntegratorState,
    load: BlockLoad,
    drive: DriveCycles,
    dt: float,
) -> tuple[IntegratorState, DrivePeriod]:
    """DriveCycles one cycle at a time with ``backend.advance`` (the reference's way; the fast
    path runs the same loop compiled, fast._advance_drive)."""
    f0, f1, f2, f3 = drive.feedback
    cycle = drive.steps_per_cycle * dt
    saturated, iters = False, 0
    torque = error = 0.0
    for k in range(drive.cycles):
        tau = k * cycle
        position = (
            f0
            + f1 * state.travel
            + f2 * float(state.q[2])
            + f3 * (state.angle_offset + float(state.q[MOTOR]))
        )
        torque, _, error, cut = cascade_cycle(
            drive.coefficients,
            drive.loop,
            drive.mode,
            drive.position + drive.velocity * tau + 0.5 * drive.acceleration * tau * tau,
            drive.velocity + drive.acceleration * tau,
            drive.acceleration,
            position,
            float(state.v[MOTOR]),
            drive.torque,
        )
        saturated |= bool(cut)
        state, n = backend.advance(
            matrices, state, replace(load, motor_torque=torque), drive.steps_per_cycle, dt
        )
        iters += n
    return state, DrivePeriod(torque, error, saturated, iters)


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
