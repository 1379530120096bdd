# SPDX-License-Identifier: Apache-2.0
"""Static equilibrium F_c(q) + F_e − K_s q = 0 (MODEL.md §7, the initial condition)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ballscrew_ros.model.build import N_DOF, Model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.drive import MOTOR
from ballscrew_ros.model.dynamics import AxisMatrices
from ballscrew_ros.solvers.errors import ConvergenceError

STEP_LIMIT = 2e-6  # m: the largest Newton step on a translation (MODEL.md §7)


@dataclass(frozen=True)
class StaticSolution:
    q: np.ndarray
    iterations: int
    residual: float


def static_equilibrium(
    model: Model,
    matrices: AxisMatrices,
    external: np.ndarray,
    ball_phase: float = 0.0,
    q_start: np.ndarray | None = None,
    max_iterations: int = 200,
    nut_position: float = 0.0,
) -> StaticSolution:
    """Newton on R = K_s q − F_c(q) − F_e with J = K_s + K_t and a 2 µm step limit, with the
    nut centre ``nut_position`` [m] from the fixed end (where the lead error is read). In servo
    mode the motor angle θ_m is held where q_start has it (the drive holds it) and the screw
    twists under p F_z; F_e then has the drive's 10 entries."""
    frames = ball_frames(model, ball_phase, 0.0, nut_position)
    act = model.active.copy()
    n = model.n_dof
    if model.drive is not None:
        act[MOTOR] = False
    q = np.zeros(n) if q_start is None else q_start.astype(float).copy()
    tol_q = model.params.integrator.tol_displacement * 1e-3
    scale = model.preload_force + float(np.abs(external[:3]).sum())
    tol_r = model.params.integrator.tol_residual * scale
    stiffness = matrices.full_stiffness()
    contact = np.zeros(n)
    tangent = np.zeros((n, n))
    step = np.inf
    for it in range(max_iterations):
        cs = contact_state(model, frames, q[:N_DOF])
        contact[:N_DOF] = cs.force
        if matrices.stiffness_coupling is None:
            resid = (matrices.stiffness * q - contact - external)[act]
        else:
            resid = (stiffness @ q - contact - external)[act]
        r_max = float(np.max(np.abs(resid)))
        if step < tol_q and r_max <= tol_r:
            return StaticSolution(q=q, iterations=it, residual=r_max)
        assert cs.tangent is not None
        tangent[:N_DOF, :N_DOF] = cs.tangent
        jac = (stiffness + tangent)[np.ix_(act, act)]
        dq = np.linalg.solve(jac, resid)
        big = float(np.max(np.abs(dq[: min(6, dq.size)]))) if dq.size else 0.0  # translations
        if big > STEP_LIMIT:
            dq *= STEP_LIMIT / big
        q[act] -= dq
        step = float(np.max(np.abs(dq)))
    state = ", ".join(f"{n}={v:.4g}" for n, v in zip(model.dof_names, q))
    raise ConvergenceError(
        f"static equilibrium did not converge in {max_iterations} iterations "
        f"(residual {r_max:.3g} N, last step {step:.3g} m; {state})"
    )
