# SPDX-License-Identifier: Apache-2.0
"""Newmark-β (average acceleration) with Newton–Raphson on the analytic tangent: the reference
implementation of MODEL.md §7, in numpy. The compiled fast path must agree with it to 1e-9."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ballscrew_ros.model.build import DOF_NAMES, Model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.dynamics import AxisMatrices, external_force
from ballscrew_ros.solvers.errors import ConvergenceError


@dataclass(frozen=True)
class IntegratorState:
    """The integrated state: model time, q, q̇, q̈ and the phases and nominal feed motion."""

    t: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    ball_phase: float          # θ_m = ∫ω_m dt [rad]
    excitation_phase: float    # ∫ω dt of the harmonic load [rad]
    travel: float              # nominal worktable travel from the start position [m]
    feed_velocity: float       # nominal feed velocity [m/s]


@dataclass(frozen=True)
class BlockLoad:
    """Loads held over a block of steps: F_0 (3,), A (3,), ω [rad/s], and the feed acceleration."""

    force: np.ndarray
    amplitude: np.ndarray
    omega: float
    feed_acceleration: float


def advance_kinematics(model: Model, state: IntegratorState, dt: float,
                       feed_acceleration: float, omega: float) -> tuple[float, float, float, float]:
    """Exact integrals over one step with constant feed acceleration: v_feed, travel, θ_m, ωt."""
    v1 = state.feed_velocity + feed_acceleration * dt
    v_mid = 0.5 * (state.feed_velocity + v1)
    return (v1, state.travel + v_mid * dt,
            state.ball_phase + model.ball_centre_speed(v_mid) * dt,   # θ_m = ∫ω_m dt, ω_m ∝ v
            state.excitation_phase + omega * dt)


def newmark_step(model: Model, matrices: AxisMatrices, state: IntegratorState, load: BlockLoad,
                 dt: float) -> tuple[IntegratorState, int]:
    """One step n → n+1; retried with halved substeps when Newton fails (MODEL.md §7)."""
    try:
        return _newton_step(model, matrices, state, load, dt)
    except ConvergenceError:
        if dt <= model.params.integrator.dt / 2 ** model.params.integrator.max_halvings:
            raise
    iters = 0
    for _ in range(2):
        state, n = newmark_step(model, matrices, state, load, dt / 2)
        iters += n
    return state, iters


def _newton_step(model: Model, matrices: AxisMatrices, state: IntegratorState, load: BlockLoad,
                 dt: float) -> tuple[IntegratorState, int]:
    ip = model.params.integrator
    beta, gamma = ip.beta, ip.gamma
    v_feed, travel, ball_phase, exc_phase = advance_kinematics(
        model, state, dt, load.feed_acceleration, load.omega)
    f_e = external_force(load.force, load.amplitude, exc_phase, load.feed_acceleration,
                         model.params.geometry.table_mass)
    frames = ball_frames(model, ball_phase)
    act = model.active
    m, c, k_s = matrices.mass, matrices.damping, matrices.stiffness
    jac_const = np.diag(m / (beta * dt * dt) + k_s) + gamma / (beta * dt) * c
    tol_r = ip.tol_residual * (model.preload_force + float(np.abs(f_e[:3]).sum()))
    q_n, v_n, a_n = state.q, state.v, state.a
    q = q_n + dt * v_n + 0.5 * dt * dt * a_n                        # predictor
    q[~act] = 0.0
    step = np.inf
    for it in range(ip.max_iterations + 1):
        a = (q - q_n - dt * v_n) / (beta * dt * dt) - (0.5 / beta - 1.0) * a_n
        v = v_n + dt * ((1.0 - gamma) * a_n + gamma * a)
        cs = contact_state(model, frames, q, with_tangent=True)
        resid = (m * a + c @ v + k_s * q - cs.force - f_e)[act]
        r_max = float(np.max(np.abs(resid)))
        if (step < ip.tol_displacement or it == 0) and r_max <= tol_r:
            a[~act] = 0.0
            v[~act] = 0.0
            return IntegratorState(t=state.t + dt, q=q, v=v, a=a, ball_phase=ball_phase,
                                   excitation_phase=exc_phase, travel=travel,
                                   feed_velocity=v_feed), it
        if it == ip.max_iterations:
            break
        jac = (jac_const + cs.tangent)[np.ix_(act, act)]
        dq = np.linalg.solve(jac, resid)
        q[act] -= dq
        step = float(np.max(np.abs(dq)))
    names = ", ".join(f"{n}={x:.6g}" for n, x in zip(DOF_NAMES, q))
    raise ConvergenceError(
        f"Newton did not converge at t = {state.t + dt:.9g} s (dt = {dt:.3g} s) after "
        f"{ip.max_iterations} iterations: residual {r_max:.3g} N, last |Δq| {step:.3g} m; "
        f"state {names}")


def initial_acceleration(model: Model, matrices: AxisMatrices, q: np.ndarray, v: np.ndarray,
                         ball_phase: float, f_e: np.ndarray) -> np.ndarray:
    """a_0 = M⁻¹(F_e(0) + F_c(q_0, 0) − C v_0 − K_s q_0)  (MODEL.md §7)."""
    cs = contact_state(model, ball_frames(model, ball_phase), q, with_tangent=False)
    a = (f_e + cs.force - matrices.damping @ v - matrices.stiffness * q) / matrices.mass
    a[~model.active] = 0.0
    return a


def run_reference(model: Model, matrices: AxisMatrices, state: IntegratorState, load: BlockLoad,
                  n_steps: int, dt: float | None = None) -> tuple[list[IntegratorState], int]:
    """n_steps reference steps; returns every state and the total Newton iterations."""
    dt = model.params.integrator.dt if dt is None else dt
    states, iters = [], 0
    for _ in range(n_steps):
        state, n = newmark_step(model, matrices, state, load, dt)
        iters += n
        states.append(state)
    return states, iters


