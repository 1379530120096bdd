# SPDX-License-Identifier: Apache-2.0
"""Test support: the compiled fast backend against the reference, the comparison every
imperfection's solver tests make (to a stated relative tolerance, never bit for bit: another
CPU or the kernels' reassociation gives other last bits)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ballscrew_ros.model.build import Model
from ballscrew_ros.model.contact import BallFrames, ball_frames, contact_state
from ballscrew_ros.session import Session
from ballscrew_ros.solvers.backend import ReferenceBackend
from ballscrew_ros.solvers.fast import FastBackend
from ballscrew_ros.solvers.newmark import BlockLoad, IntegratorState

#: fast against reference, relative to the largest entry
REL = 1e-9


def assert_contact_agrees(
    model: Model,
    fast: FastBackend,
    q: np.ndarray,
    phase: float,
    distance: float = 0.0,
    nut: float = 0.0,
    frames: BallFrames | None = None,
    rel: float = REL,
) -> None:
    """F_c and K_t of the compiled kernels equal contact.contact_state's at q, the ball phase,
    the run's nut travel and the nut's position (``frames``: the reference's, if at hand)."""
    ref = contact_state(model, frames or ball_frames(model, phase, distance, nut), q)
    force, tangent = fast.contact_force(q, phase, True, distance, nut)
    where = f"ball phase {phase}, nut at {nut} m"
    assert np.abs(force - ref.force).max() <= rel * np.abs(ref.force).max(), where
    assert np.abs(tangent - ref.tangent).max() <= rel * np.abs(ref.tangent).max(), where


def max_relative(ref: list[IntegratorState], fast: list[IntegratorState], name: str) -> float:
    """max over a run of |fast − ref| per DOF, relative to that DOF's largest |ref|; DOFs that
    never move (exact zeros) must stay exact zeros."""
    r = np.array([getattr(s, name) for s in ref])
    f = np.array([getattr(s, name) for s in fast])
    scale = np.abs(r).max(axis=0)
    moving = scale > 0
    assert np.all(f[:, ~moving] == 0.0)
    return float(np.max(np.abs(f - r)[:, moving].max(axis=0) / scale[moving]))


def assert_states_agree(ref: IntegratorState, fast: IntegratorState, rel: float = REL) -> None:
    """q, v and a of two integrator states equal, relative to the reference's largest entry."""
    for name in ("q", "v", "a"):
        x, y = getattr(ref, name), getattr(fast, name)
        assert np.abs(y - x).max() <= rel * np.abs(x).max(), name


def servo_torque_loads(blocks: int, force_z: float = -3000.0) -> list[BlockLoad]:
    """Servo mode's loads of the solver tests: a constant axial force and a motor torque that
    swings ±6 N·m over the blocks (the nut turns both ways)."""
    return [
        BlockLoad(
            force=np.array([0.0, 0.0, force_z]),
            amplitude=np.zeros(3),
            omega=0.0,
            feed_acceleration=0.0,
            motor_torque=6.0 * np.sin(0.3 * k),
        )
        for k in range(blocks)
    ]


def advance_both(
    session: Session, loads: Iterable[BlockLoad], steps: int, dt: float, every_block: bool = False
) -> tuple[IntegratorState, IntegratorState]:
    """The reference's and the fast backend's states after one block of ``steps`` per load from
    the session's state, checked equal at the end (``every_block``: after each block too)."""
    ref, fast = ReferenceBackend(session.model), FastBackend(session.model)
    a = b = session.state
    for load in loads:
        a, _ = ref.advance(session.matrices, a, load, steps, dt)
        b, _ = fast.advance(session.matrices, b, load, steps, dt)
        if every_block:
            assert_states_agree(a, b)
    assert_states_agree(a, b)
    return a, b
