# SPDX-License-Identifier: Apache-2.0
"""Newmark-β (average acceleration) with Newton–Raphson on the analytic tangent: the reference
implementation of MODEL.md §7, in numpy. The compiled fast path must agree with it to 1e-9."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballscrew_ros.model.build import N_DOF, Model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.drive import MOTOR, NUT, friction_torques
from ballscrew_ros.model.dynamics import AxisMatrices, drive_external_force, external_force
from ballscrew_ros.model.imperfections import wear_distance
from ballscrew_ros.solvers.errors import ConvergenceError


@dataclass(frozen=True)
class IntegratorState:
    """The integrated state: model time, q, q̇, q̈ and the phases and nominal feed motion. In
    servo mode the travel and feed velocity are p θ_n and p θ̇_n (model/drive.py), and
    ``axial_force`` is F_c,z on the worktable, which the next step's friction torques take."""

    t: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    ball_phase: float  # θ_m = ∫ω_m dt [rad]
    excitation_phase: float  # ∫ω dt of the harmonic load [rad]
    travel: float  # nominal worktable travel from the start position [m]
    feed_velocity: float  # nominal feed velocity [m/s]
    axial_force: float = 0.0  # F_c,z of this state [N] (servo mode; 0 in kinematic mode)
    #: servo mode: rotation [rad] to add to q's θ_m and θ_n for their absolute angles. Every
    #: accepted step folds θ_n into it (both backends alike): the equations hold only
    #: differences of the two angles and their rates, and the Newmark acceleration
    #: (q − q_n − Δt v_n)/(βΔt²) keeps its precision only while q stays small.
    angle_offset: float = 0.0
    #: the nut's travel since the start, of either sense, ∫|v_feed| dt [m]: what wears the
    #: preload (imperfections.preload_loss_per_km)
    distance: float = 0.0
    #: the nut centre's position from the fixed end at travel 0 [m]: the lead error is read at
    #: origin + travel (imperfections.lead_error)
    origin: float = 0.0


@dataclass(frozen=True)
class BlockLoad:
    """Loads held over a block of steps: F_0 (3,), A (3,), ω [rad/s], the feed acceleration
    (kinematic mode) and the motor torque [N m] (servo mode)."""

    force: np.ndarray
    amplitude: np.ndarray
    omega: float
    feed_acceleration: float
    motor_torque: float = 0.0


@dataclass(frozen=True)
class DriveCycles:
    """One output period of servo mode as a backend runs it: ``cycles`` drive cycles of
    ``steps_per_cycle`` Newmark steps, the cascade (axis/cascade.py, its ``coefficients`` and
    ``loop`` arrays, stepped in place) run at each cycle's start and its torque held over the
    cycle. The set-point at τ from the period's start is x0 + v0 τ + ½ a τ², v0 + a τ, a;
    ``mode`` the cascade loop (cascade.POSITION_LOOP, ...), ``torque`` torque mode's command;
    the position feedback is f0 + f1 travel + f2 z_w + f3 (angle offset + θ_m) (``feedback``:
    the motor encoder or the linear scale, Session._feedback)."""

    cycles: int
    steps_per_cycle: int
    position: float
    velocity: float
    acceleration: float
    mode: int
    torque: float
    feedback: tuple[float, float, float, float]
    coefficients: np.ndarray
    loop: np.ndarray


@dataclass(frozen=True)
class DrivePeriod:
    """What the cycles of one period give: the last cycle's torque [N m] and velocity error
    [rad/s], whether the torque limit cut in any cycle, and the Newton iterations."""

    torque: float
    velocity_error: float
    saturated: bool
    iterations: int


def advance_kinematics(
    model: Model, state: IntegratorState, dt: float, feed_acceleration: float, omega: float
) -> tuple[float, float, float, float]:
    """Exact integrals over one step with constant feed acceleration: v_feed, travel, θ_m, ωt."""
    v1 = state.feed_velocity + feed_acceleration * dt
    v_mid = 0.5 * (state.feed_velocity + v1)
    return (
        v1,
        state.travel + v_mid * dt,
        state.ball_phase + model.ball_centre_speed(v_mid) * dt,  # θ_m = ∫ω_m dt, ω_m ∝ v
        state.excitation_phase + omega * dt,
    )


def drive_step_loads(
    model: Model, state: IntegratorState, load: BlockLoad, dt: float
) -> tuple[float, float, np.ndarray]:
    """Servo mode's θ_m (ball phase) and ωt at the step's end and F_e (10): the ball phase
    advances with the feed p θ̇_n at the step's start and the friction torques are those of the
    start state (both one step late, docs/model.md "Drive")."""
    d = model.drive
    assert d is not None
    ball_phase = state.ball_phase + model.ball_centre_speed(d.lead_per_rad * state.v[NUT]) * dt
    exc_phase = state.excitation_phase + load.omega * dt
    table = load.force + load.amplitude * math.sin(exc_phase)
    friction = friction_torques(d, state.v[MOTOR], state.v[NUT], state.axial_force)
    return (
        ball_phase,
        exc_phase,
        drive_external_force(table, d.lead_per_rad, load.motor_torque, friction),
    )


def newmark_step(
    model: Model, matrices: AxisMatrices, state: IntegratorState, load: BlockLoad, dt: float
) -> tuple[IntegratorState, int]:
    """One step n → n+1; retried with halved substeps when Newton fails (MODEL.md §7)."""
    try:
        return _newton_step(model, matrices, state, load, dt)
    except ConvergenceError:
        if dt <= model.params.integrator.dt / 2**model.params.integrator.max_halvings:
            raise
    iters = 0
    for _ in range(2):
        state, n = newmark_step(model, matrices, state, load, dt / 2)
        iters += n
    return state, iters


def _newton_step(
    model: Model, matrices: AxisMatrices, state: IntegratorState, load: BlockLoad, dt: float
) -> tuple[IntegratorState, int]:
    ip = model.params.integrator
    beta, gamma = ip.beta, ip.gamma
    drive = model.drive
    if drive is None:
        v_feed, travel, ball_phase, exc_phase = advance_kinematics(
            model, state, dt, load.feed_acceleration, load.omega
        )
        f_e = external_force(
            load.force,
            load.amplitude,
            exc_phase,
            load.feed_acceleration,
            model.params.geometry.table_mass,
        )
    else:
        ball_phase, exc_phase, f_e = drive_step_loads(model, state, load, dt)
    distance = state.distance + wear_distance(ball_phase - state.ball_phase, model.metres_per_rad)
    # the nut's position at the step's end (servo mode: its start, like the ball phase)
    nut_position = state.origin + (travel if drive is None else state.travel)
    frames = ball_frames(model, ball_phase, distance, nut_position)
    act = model.active
    m, c, k_s = matrices.mass, matrices.damping, matrices.stiffness
    m_c, k_c = matrices.mass_coupling, matrices.stiffness_coupling
    jac_const = np.diag(m / (beta * dt * dt) + k_s) + gamma / (beta * dt) * c
    if m_c is not None and k_c is not None:
        jac_const += m_c / (beta * dt * dt) + k_c
    contact = np.zeros(model.n_dof)  # F_c on every DOF (the drive DOFs take none)
    tangent = np.zeros((model.n_dof, model.n_dof))
    tol_r = ip.tol_residual * (model.preload_force + float(np.abs(f_e[:3]).sum()))
    q_n, v_n, a_n = state.q, state.v, state.a
    q = q_n + dt * v_n + 0.5 * dt * dt * a_n  # predictor
    q[~act] = 0.0
    step = np.inf
    for it in range(ip.max_iterations + 1):
        a = (q - q_n - dt * v_n) / (beta * dt * dt) - (0.5 / beta - 1.0) * a_n
        v = v_n + dt * ((1.0 - gamma) * a_n + gamma * a)
        cs = contact_state(model, frames, q[:N_DOF], with_tangent=True)
        contact[:N_DOF] = cs.force
        full = m * a + c @ v + k_s * q
        if m_c is not None and k_c is not None:
            full += m_c @ a + k_c @ q
        resid = (full - contact - f_e)[act]
        r_max = float(np.max(np.abs(resid)))
        if (step < ip.tol_displacement or it == 0) and r_max <= tol_r:
            a[~act] = 0.0
            v[~act] = 0.0
            if drive is None:
                return IntegratorState(
                    t=state.t + dt,
                    q=q,
                    v=v,
                    a=a,
                    ball_phase=ball_phase,
                    excitation_phase=exc_phase,
                    travel=travel,
                    feed_velocity=v_feed,
                    distance=distance,
                    origin=state.origin,
                ), it
            # θ_n folded into the angle offset (θ_m keeps its difference to it)
            shift = q[NUT]
            q[MOTOR] -= shift
            q[NUT] = 0.0
            offset = state.angle_offset + shift
            return IntegratorState(
                t=state.t + dt,
                q=q,
                v=v,
                a=a,
                ball_phase=ball_phase,
                excitation_phase=exc_phase,
                travel=drive.lead_per_rad * offset,
                feed_velocity=drive.lead_per_rad * v[NUT],
                axial_force=float(cs.force[2]),
                angle_offset=offset,
                distance=distance,
                origin=state.origin,
            ), it
        if it == ip.max_iterations:
            break
        assert cs.tangent is not None
        tangent[:N_DOF, :N_DOF] = cs.tangent
        jac = (jac_const + tangent)[np.ix_(act, act)]
        dq = np.linalg.solve(jac, resid)
        q[act] -= dq
        step = float(np.max(np.abs(dq)))
    names = ", ".join(f"{n}={x:.6g}" for n, x in zip(model.dof_names, q))
    raise ConvergenceError(
        f"Newton did not converge at t = {state.t + dt:.9g} s (dt = {dt:.3g} s) after "
        f"{ip.max_iterations} iterations: residual {r_max:.3g} N, last |Δq| {step:.3g} m; "
        f"state {names}"
    )


def initial_acceleration(
    model: Model,
    matrices: AxisMatrices,
    q: np.ndarray,
    v: np.ndarray,
    ball_phase: float,
    f_e: np.ndarray,
    nut_position: float = 0.0,
) -> np.ndarray:
    """a_0 = M⁻¹(F_e(0) + F_c(q_0, 0) − C v_0 − K_s q_0)  (MODEL.md §7)."""
    cs = contact_state(
        model, ball_frames(model, ball_phase, 0.0, nut_position), q[:N_DOF], with_tangent=False
    )
    if matrices.mass_coupling is None:
        a: np.ndarray = (
            f_e + cs.force - matrices.damping @ v - matrices.stiffness * q
        ) / matrices.mass
        a[~model.active] = 0.0
        return a
    contact = np.zeros(model.n_dof)
    contact[:N_DOF] = cs.force
    rhs = f_e + contact - matrices.damping @ v - matrices.full_stiffness() @ q
    act = model.active
    a = np.zeros(model.n_dof)
    a[act] = np.linalg.solve(matrices.full_mass()[np.ix_(act, act)], rhs[act])
    return a


def run_reference(
    model: Model,
    matrices: AxisMatrices,
    state: IntegratorState,
    load: BlockLoad,
    n_steps: int,
    dt: float | None = None,
) -> tuple[list[IntegratorState], int]:
    """n_steps reference steps; returns every state and the total Newton iterations."""
    dt = model.params.integrator.dt if dt is None else dt
    states, iters = [], 0
    for _ in range(n_steps):
        state, n = newmark_step(model, matrices, state, load, dt)
        iters += n
        states.append(state)
    return states, iters
