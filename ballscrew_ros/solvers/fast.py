# SPDX-License-Identifier: Apache-2.0
"""The compiled fast path of the Newmark–Newton step (MODEL.md §7): the same equations, the same
convergence rule and substep halving as :mod:`ballscrew_ros.solvers.newmark`, in numba.

How it saves the flops (issue 7):

* A whole block of steps runs in one call (a call from Python costs microseconds); every work
  array is allocated once, in :class:`FastBackend`, and nothing is allocated in the loop.
* The balls are evenly spaced, so cos/sin ψ_i come from one rotation per step and section:
  ψ_i = iΔφ + φ with φ = mod(θ_m + phase, Δφ) (the reference's floor-mod, in strict arithmetic,
  so every ball enters and leaves at the same step), cos ψ_i = cos iΔφ cos φ − sin iΔφ sin φ.
* The rows U_i = [e_rᵀB_i; bᵀB_i] have the form [−e, e, g], so each ball needs only its reduced
  2×5 rows V_i = [e, g]: d_i = d0_i + V_i (u, θ) with u = q_s − q_w, F_c from the 5-vector
  Σ V_iᵀ Q_i n̂_i, and K_t from the 5×5 sum Σ V_iᵀ H_i V_i, H_i the 2×2 normal-plane stiffness
  k_n n̂n̂ᵀ + (Q/A)(I − n̂n̂ᵀ); the 8×8 tangent is assembled from its blocks.
* The ball loops have no branches (contact loss is max(wδ, 0)); balls in the return (w = 0)
  stay in them and add exact zeros, as in the reference. The loops vectorise (fastmath
  reassociation, so sums differ from numpy's in the last bits; NaN keeps its meaning).
* The Newton matrix M/βΔt² + γC/βΔt + K_s + K_t is symmetric positive definite: a hand-written
  8×8 LDLᵀ replaces LAPACK. An inactive DOF (single-DOF model) gets a unit row and column, which
  solves exactly the reference's active submatrix.
* The residual is formed only after the force; the tangent only when the step is not accepted.

Optional: ``tangent_refresh = N > 0`` keeps the factor of the Newton matrix for N steps (modified
Newton; the residual is still checked at every iteration with the same rule, and a step that does
not converge on the kept factor is redone with a fresh one). The default, 0, is the exact-tangent
Newton of the reference.

Not implemented here: ``recirculation.release = "neighbour"`` (its tangent is not symmetric and
couples balls); :func:`supports` says so, and ``make_backend(model, "auto")`` takes the reference.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from ballscrew_ros.axis import cascade
from ballscrew_ros.axis.cascade import cascade_cycle
from ballscrew_ros.model.build import N_DOF, Model
from ballscrew_ros.model.dynamics import AxisMatrices
from ballscrew_ros.model.imperfections import (
    N_SP,
    SP_ANGLE,
    SP_ARC,
    SP_BALL,
    SP_DEPTH,
    SP_HALF,
    SP_RADIUS,
    SP_SECTION,
    SP_SURFACE,
)
from ballscrew_ros.params import SPALL_SURFACES
from ballscrew_ros.solvers.errors import ConvergenceError
from ballscrew_ros.solvers.kernel_cache import drop_stale
from ballscrew_ros.solvers.newmark import BlockLoad, DriveCycles, DrivePeriod, IntegratorState
from ballscrew_ros.solvers.step import ContactSummary

# every source these kernels compile: an edit of any of them recompiles them all
drop_stale([Path(__file__), Path(cascade.__file__)])

#: reassociation lets the ball sums vectorise; NaN and infinity keep their IEEE meaning
_FASTMATH = {"reassoc", "contract", "nsz", "arcp"}
_JIT: dict[str, Any] = {"nogil": True, "cache": True, "error_model": "numpy"}
# (numba passes a caller's fastmath on to callees that do not set it: the strict ones say False)

# -- constants of the model in one float array (index names) -------------------------------------
(
    _SPACING,
    _LOADED,
    _TRANS,
    _C_LAM,
    _S_LAM,
    _C_A0,
    _S_A0,
    _PITCH_R,
    _GROOVE_OFF,
    _LEAD,
    _DELTA0,
    _A0,
    _K_HERTZ,
    _OMEGA_GAIN,
    _OMEGA_SHAPE,
    _TABLE_MASS,
    _PRELOAD,
    _BETA,
    _GAMMA,
    _TOL_Q,
    _TOL_R,
    _DT_MIN,
    _PHASE_L,
    _PHASE_R,
    _INV_TRANS,
    _Z_PER_RAD,
    _ALPHA0,
    # the drive (servo mode, model/drive.py): p, T_p, 1/η − 1, T_c, ω_ε
    _P,
    _DRAG,
    _EFF_LOSS,
    _COULOMB,
    _SMOOTH,
    # the imperfections (model/imperfections.py): nut travel per rad of θ_m, N_c (0: no
    # scatter), 1 where the preload wears (else d0 is constant), 1 with a lead error, 1 with a
    # wavy screw groove, nut groove, 1 with a spall
    _M_PER_RAD,
    _N_CIRCUIT,
    _WORN,
    _LEAD_ERR,
    _WAVY_S,
    _WAVY_N,
    _SPALLED,
) = range(39)
_N_GEO = 39
# the spall surfaces' codes (the rows of the spalls table: imperfections.SP_*)
_SCREW_SPALL, _BALL_SPALL = SPALL_SURFACES.index("screw"), SPALL_SURFACES.index("ball")
# integer settings (_SERVO: 1 in servo mode, 10 DOFs with the drive's couplings)
_MAX_IT, _REFRESH, _SERVO = range(3)
_MOTOR, _NUT = 8, 9
# per-slot constants (rows of `slots`): iΔφ, cos iΔφ, sin iΔφ, s_η,
# z_η0 + (r_s − r_b) s_η sin α0 cos λ, (r_s − r_b) s_η sin α0, section (0 L, 1 R), i
_SL_ANGLE, _SL_COS, _SL_SIN, _SL_SIGN, _SL_Z0, _SL_OFF_B, _SL_SEC, _SL_INDEX = range(8)
# per-ball rows of one step (`frames`): V_r = (cψ, sψ, 0, g_r6, g_r7), V_b = (b_x, b_y, b_z, g_b6,
# g_b7), d0 = (d0_r, d0_b), w, Δd of the ball in the slot
(
    _FR_R0,
    _FR_R1,
    _FR_R3,
    _FR_R4,
    _FR_B0,
    _FR_B1,
    _FR_B2,
    _FR_B3,
    _FR_B4,
    _FR_D0R,
    _FR_D0B,
    _FR_W,
    _FR_DD,
) = range(13)
_N_FR = 13
# per-ball results at one q (`balls`): n̂_r, n̂_b, Q, k_n, Q/A
_BL_NR, _BL_NB, _BL_Q, _BL_KN, _BL_QA = range(5)
# the state as numbers: scalars (t, θ_m, ωt, travel, v_feed, F_c,z, angle offset, distance,
# origin) and q, v, a
_T, _PHASE, _EXC, _TRAVEL, _VFEED, _AXIAL, _OFFSET, _DIST, _ORIGIN = range(9)
_N_SCAL = 9
# load: F_0 (3), A (3), ω, a_feed, motor torque
_OMEGA, _FEED_ACC, _TORQUE = 6, 7, 8
# error report: t, dt, residual, last |Δq|
_ERR_T, _ERR_DT, _ERR_R, _ERR_STEP = range(4)

OK, NOT_CONVERGED = 0, 1  # status of a block
FAILED, FAILED_KEPT = -1, -2  # a step that did not converge (fresh / kept factor)


def supports(model: Model) -> bool:
    """True where the fast path implements the model: all but the neighbour release."""
    return model.params.recirculation.release != "neighbour"


# -- kernels ---------------------------------------------------------------------------------------
@njit(fastmath=False, **_JIT)
def _section_phases(geo, ball_phase) -> tuple[float, float]:
    """φ = mod(θ_m + phase, Δφ) of each section (kinematics.ball_angles), in strict arithmetic so
    that every ball enters and leaves at the same step as in the reference."""
    return (
        (ball_phase + geo[_PHASE_L]) % geo[_SPACING],
        (ball_phase + geo[_PHASE_R]) % geo[_SPACING],
    )


@njit(fastmath=False, **_JIT)
def _first_balls(geo, slots, ball_phase) -> tuple[int, int]:
    """The ball in each section's first slot, (i_min − m) mod N_c with m = ⌊(θ_m + phase)/Δφ⌋
    the floor of _section_phases' mod (imperfections.ball_deviation); slot j after it holds
    ball first + j (the deviation table runs on past N_c, so no index wraps)."""
    n = slots.shape[1] // 2
    m_l = (ball_phase + geo[_PHASE_L]) // geo[_SPACING]
    m_r = (ball_phase + geo[_PHASE_R]) // geo[_SPACING]
    n_c = geo[_N_CIRCUIT]
    return int((slots[_SL_INDEX, 0] - m_l) % n_c), int((slots[_SL_INDEX, n] - m_r) % n_c)


@njit(fastmath=False, **_JIT)
def _interp_from(table, x, j) -> tuple[float, int]:
    """table[1] at x, linear between the points table[0] and held beyond its ends (np.interp's
    rule: the preload schedule, the lead-error table), and the segment x lies in, searched
    from segment j on (x at or beyond table[0, j]: a caller with increasing x walks the
    table once)."""
    k = table.shape[1]
    while j < k - 2 and table[0, j + 1] <= x:
        j += 1
    if x <= table[0, 0]:
        return float(table[1, 0]), j
    if x >= table[0, k - 1]:
        return float(table[1, k - 1]), j
    slope = (table[1, j + 1] - table[1, j]) / (table[0, j + 1] - table[0, j])
    return float(slope * (x - table[0, j]) + table[1, j]), j


@njit(fastmath=False, **_JIT)
def _interference(geo, wear, distance) -> float:
    """A0 + δ0 f(s)^{2/3} (imperfections.interference_scale): f of the schedule (_interp)."""
    return float(geo[_A0] + geo[_DELTA0] * _interp_from(wear, distance, 0)[0] ** (2.0 / 3.0))


@njit(fastmath=_FASTMATH, **_JIT)
def _add_waviness(waviness, surface, first, frames, j0, n) -> None:
    """frames' Δd row of slots j0 … j0 + n − 1 (n ≥ 2) += w(φ) = Σ a_k cos(k φ + p_k) of one
    groove (imperfections.groove_waviness) at φ = first + (j − j0) Δφ: two cosines per order,
    the rest by cos(x + 2θ) = 2 cos θ cos(x + θ) − cos x with θ = kΔφ (kernel_waviness), one
    multiply-add a slot. Whole orders: k φ is taken with φ mod 2π, a small angle."""
    first = first % (2.0 * math.pi)
    for k in range(waviness.shape[2]):
        amplitude = waviness[surface, 1, k]
        if amplitude == 0.0:
            continue
        angle = waviness[surface, 0, k] * first + waviness[surface, 2, k]
        before, now = math.cos(angle), math.cos(angle + waviness[surface, 3, k])
        twice_cos = waviness[surface, 4, k]
        frames[_FR_DD, j0] += amplitude * before
        for j in range(j0 + 1, j0 + n):
            frames[_FR_DD, j] += amplitude * now
            before, now = now, twice_cos * now - before


@njit(fastmath=_FASTMATH, **_JIT)
def _spall_profile(depth, half, radius, s) -> float:
    """h(s) = min(D, r_b − √(r_b² − x²)), x = L/2 − |s| clipped to [0, r_b] (imperfections.
    spall_profile, one point)."""
    x = min(max(half - abs(s), 0.0), radius)
    return float(min(depth, radius - math.sqrt(radius * radius - x * x)))


@njit(fastmath=_FASTMATH, **_JIT)
def _wrap(angle) -> float:
    """An angle in [−π, π) (imperfections.wrap)."""
    return float((angle + math.pi) % (2.0 * math.pi) - math.pi)


@njit(fastmath=_FASTMATH, **_JIT)
def _add_spalls(geo, spalls, sec, first, first_ball, travel, nut_position, frames, j0, n) -> None:
    """frames' Δd row of section ``sec``'s slots j0 … j0 + n − 1 −= h of every spall under their
    balls (imperfections.spall_drops): ``first`` the angle 2π z_i/P_h of the first slot's ball
    (the next slots' are Δφ apart), ``first_ball`` the ball in it (_first_balls), ``travel``
    θ_m + the section's phase. A groove spall visits only the slots within L/2 of its centre
    (h = 0 beyond), a ball spall the slot holding its ball (none while the ball is in the
    return), at both races."""
    spacing = geo[_SPACING]
    for k in range(spalls.shape[0]):
        depth, half, radius = spalls[k, SP_DEPTH], spalls[k, SP_HALF], spalls[k, SP_RADIUS]
        arc, angle = spalls[k, SP_ARC], spalls[k, SP_ANGLE]
        code = int(spalls[k, SP_SURFACE])
        if depth == 0.0 or (code != _SCREW_SPALL and int(spalls[k, SP_SECTION]) != sec):
            continue
        if code == _BALL_SPALL:
            # slot j' of the section holds ball (first + j') mod N_c (_first_balls)
            j = (int(spalls[k, SP_BALL]) - first_ball) % int(geo[_N_CIRCUIT])
            if j < n:
                spin = angle * travel  # χ = (ω_b/ω_m)(θ_m + phase)
                frames[_FR_DD, j0 + j] -= _spall_profile(
                    depth, half, radius, arc * _wrap(spin)
                ) + _spall_profile(depth, half, radius, arc * _wrap(spin - math.pi))
            continue
        # s = ρ (φ − φ_c), φ = 2π z_i/P_h round the nut, less 2π z_nut/P_h on the screw
        phi0 = first - (nut_position / geo[_Z_PER_RAD] if code == _SCREW_SPALL else 0.0)
        centre = (angle - phi0) / spacing  # the slot at the centre
        reach = half / (arc * spacing) + 1.0  # the slots within L/2, and one
        for j in range(
            max(0, int(math.ceil(centre - reach))), min(n, int(math.floor(centre + reach)) + 1)
        ):
            frames[_FR_DD, j0 + j] -= _spall_profile(
                depth, half, radius, arc * (phi0 + j * spacing - angle)
            )


@njit(fastmath=_FASTMATH, **_JIT)
def _frames(
    geo, slots, deviation, wear, lead, waviness, spalls, ball_phase, distance, nut_position, frames
) -> None:
    """Every slot's rows V_i, weight w_i, d0_i and the Δd of its ball at θ_m, the run's nut
    travel and the nut's position (contact.ball_frames); b_z is a constant row set once.
    Return balls (w = 0) stay in: they add exact zeros, as in the reference, and the loop
    needs no branches."""
    phi_l, phi_r = _section_phases(geo, ball_phase)
    c_l, s_l = math.cos(phi_l), math.sin(phi_l)
    c_r, s_r = (c_l, s_l) if phi_r == phi_l else (math.cos(phi_r), math.sin(phi_r))
    c_lam, s_lam, z_per_rad = geo[_C_LAM], geo[_S_LAM], geo[_Z_PER_RAD]
    loaded, trans, inv_trans = geo[_LOADED], geo[_TRANS], geo[_INV_TRANS]
    radius = geo[_PITCH_R] + geo[_GROOVE_OFF] * geo[_C_A0]  # r_p + (r_s − r_b) cos α0
    for j in range(slots.shape[1]):
        right = slots[_SL_SEC, j] > 0.0
        phi = phi_r if right else phi_l
        c_phi = c_r if right else c_l
        s_phi = s_r if right else s_l
        psi = slots[_SL_ANGLE, j] + phi  # ψ_i = iΔφ + mod(θ_m, Δφ)
        c = slots[_SL_COS, j] * c_phi - slots[_SL_SIN, j] * s_phi
        s = slots[_SL_SIN, j] * c_phi + slots[_SL_COS, j] * s_phi
        # C_s = r_p e_r + z_i e_z + (r_s − r_b) e0,  e0 = cos α0 e_r + s_η sin α0 b
        off_b = slots[_SL_OFF_B, j]  # (r_s − r_b) s_η sin α0
        bx, by = s_lam * s, -s_lam * c
        x = radius * c + off_b * bx
        y = radius * s + off_b * by
        z = slots[_SL_Z0, j] + z_per_rad * psi  # z_η0 + P_h ψ/2π + off_b cos λ
        frames[_FR_R0, j] = c
        frames[_FR_R1, j] = s
        frames[_FR_R3, j] = -z * s
        frames[_FR_R4, j] = z * c
        frames[_FR_B0, j] = bx
        frames[_FR_B1, j] = by
        frames[_FR_B3, j] = -z * by + y * c_lam
        frames[_FR_B4, j] = z * bx - x * c_lam
        # w(ψ) (recirculation.transition_weights): the ramps, or abrupt with φ_t = 0
        ramp = min(
            max(min((psi + trans) * inv_trans, (loaded + trans - psi) * inv_trans), 0.0), 1.0
        )
        inside = 1.0 if (psi >= 0.0 and psi <= loaded) else 0.0
        frames[_FR_W, j] = ramp if trans > 0.0 else inside
    n = slots.shape[1] // 2
    if geo[_N_CIRCUIT] > 0.0 or geo[_WAVY_S] > 0.0 or geo[_WAVY_N] > 0.0 or geo[_SPALLED] > 0.0:
        # the ball in each slot and its Δd (imperfections.py; the table is 0 without scatter)
        # + the grooves' waviness under it − the spalls' drops (contact.ball_frames); without
        # any of them the row stays 0
        first_l, first_r = _first_balls(geo, slots, ball_phase) if geo[_N_CIRCUIT] > 0.0 else (0, 0)
        for j in range(n):
            frames[_FR_DD, j] = deviation[0, first_l + j]
            frames[_FR_DD, n + j] = deviation[1, first_r + j]
        for sec in range(2):
            j0 = sec * n
            # the angle round the axis 2π z_i/P_h of the section's first ball, z_i =
            # z_η0 + P_h ψ_i/2π its centre from O2; the next slots' are Δφ apart
            first = (
                (slots[_SL_Z0, j0] - slots[_SL_OFF_B, j0] * c_lam) / z_per_rad
                + slots[_SL_ANGLE, j0]
                + (phi_r if sec else phi_l)
            )
            if geo[_WAVY_S] > 0.0:
                # on the screw less its turn 2π z_nut/P_h
                _add_waviness(waviness, 0, first - nut_position / z_per_rad, frames, j0, n)
            if geo[_WAVY_N] > 0.0:
                _add_waviness(waviness, 1, first, frames, j0, n)
            if geo[_SPALLED] > 0.0:
                _add_spalls(
                    geo,
                    spalls,
                    sec,
                    first,
                    first_r if sec else first_l,
                    ball_phase + (geo[_PHASE_R] if sec else geo[_PHASE_L]),
                    nut_position,
                    frames,
                    j0,
                    n,
                )
    if geo[_WORN] > 0.0 or geo[_LEAD_ERR] > 0.0:
        # d0_i = (A0 + δ0(s)) (cos α0, s_η sin α0) + (0, e(z_i) cos λ); without wear or lead
        # error the rows stay constant
        radius0 = _interference(geo, wear, distance)
        segment = 0
        for j in range(2 * n):
            frames[_FR_D0R, j] = radius0 * geo[_C_A0]
            frames[_FR_D0B, j] = radius0 * slots[_SL_SIGN, j] * geo[_S_A0]
            if geo[_LEAD_ERR] > 0.0:
                # the ball centre z_i = C_s,z − (r_s − r_b) s_η sin α0 cos λ, from the fixed
                # end; z rises with the slot within a section (the walk restarts at each)
                z_ball = (
                    slots[_SL_Z0, j]
                    + z_per_rad * (slots[_SL_ANGLE, j] + (phi_r if j >= n else phi_l))
                    - slots[_SL_OFF_B, j] * c_lam
                )
                e, segment = _interp_from(lead, nut_position + z_ball, 0 if j == n else segment)
                frames[_FR_D0B, j] += e * c_lam


@njit(fastmath=_FASTMATH, **_JIT)
def _contact_force(geo, frames, n, q, balls, force) -> None:
    """F_c at q and, per ball, n̂, Q, k_n and Q/A (contact.contact_state, Eqs. 14–19, 27–29)."""
    a0, k = geo[_A0], geo[_K_HERTZ]
    u0, u1, u2 = q[3] - q[0], q[4] - q[1], q[5] - q[2]
    t0, t1 = q[6], q[7]
    p0 = p1 = p2 = g0 = g1 = 0.0
    for i in range(n):
        r0, r1, r3, r4 = frames[_FR_R0, i], frames[_FR_R1, i], frames[_FR_R3, i], frames[_FR_R4, i]
        b0, b1, b2 = frames[_FR_B0, i], frames[_FR_B1, i], frames[_FR_B2, i]
        b3, b4 = frames[_FR_B3, i], frames[_FR_B4, i]
        d_r = frames[_FR_D0R, i] + r0 * u0 + r1 * u1 + r3 * t0 + r4 * t1
        d_b = frames[_FR_D0B, i] + b0 * u0 + b1 * u1 + b2 * u2 + b3 * t0 + b4 * t1
        big_a = math.sqrt(d_r * d_r + d_b * d_b)  # A_i = |d_i|
        inv_a = 1.0 / big_a
        n_r, n_b = d_r * inv_a, d_b * inv_a
        w = frames[_FR_W, i]
        # [w δ_i]_+, δ_i = A_i − A0 + Δd_i (contact.contact_state)
        eff = max(w * (big_a - a0 + frames[_FR_DD, i]), 0.0)
        root = math.sqrt(eff)
        load = k * eff * root  # Q_i = K [w δ_i]_+^{3/2}
        balls[_BL_NR, i] = n_r
        balls[_BL_NB, i] = n_b
        balls[_BL_Q, i] = load
        balls[_BL_KN, i] = 1.5 * k * root * w  # k_n = ∂Q/∂δ = 1.5 K w^{3/2} δ^{1/2}
        balls[_BL_QA, i] = load * inv_a
        f_r, f_b = load * n_r, load * n_b
        p0 += f_r * r0 + f_b * b0
        p1 += f_r * r1 + f_b * b1
        p2 += f_b * b2
        g0 += f_r * r3 + f_b * b3
        g1 += f_r * r4 + f_b * b4
    # F_c = −Σ U_iᵀ Q_i n̂_i with U_i = [−e, e, g]
    force[0], force[1], force[2] = p0, p1, p2
    force[3], force[4], force[5] = -p0, -p1, -p2
    force[6], force[7] = -g0, -g1


@njit(fastmath=_FASTMATH, **_JIT)
def _add_tangent(frames, n, balls, jac) -> None:
    """jac += K_t = Σ U_iᵀ H_i U_i at the last _contact_force, from the 5×5 sum
    S = Σ V_iᵀ H_i V_i (15 entries), H_i = (Q/A) I + (k_n − Q/A) n̂n̂ᵀ."""
    s00 = s01 = s02 = s03 = s04 = s11 = s12 = s13 = s14 = s22 = s23 = s24 = 0.0
    s33 = s34 = s44 = 0.0
    for i in range(n):
        r0, r1, r3, r4 = frames[_FR_R0, i], frames[_FR_R1, i], frames[_FR_R3, i], frames[_FR_R4, i]
        b0, b1, b2 = frames[_FR_B0, i], frames[_FR_B1, i], frames[_FR_B2, i]
        b3, b4 = frames[_FR_B3, i], frames[_FR_B4, i]
        n_r, n_b, qa = balls[_BL_NR, i], balls[_BL_NB, i], balls[_BL_QA, i]
        c = balls[_BL_KN, i] - qa
        h_rr, h_rb, h_bb = qa + c * n_r * n_r, c * n_r * n_b, qa + c * n_b * n_b
        # rows of H V (V_r,2 = 0)
        w0, w1, w2 = h_rr * r0 + h_rb * b0, h_rr * r1 + h_rb * b1, h_rb * b2
        w3, w4 = h_rr * r3 + h_rb * b3, h_rr * r4 + h_rb * b4
        x0, x1, x2 = h_rb * r0 + h_bb * b0, h_rb * r1 + h_bb * b1, h_bb * b2
        x3, x4 = h_rb * r3 + h_bb * b3, h_rb * r4 + h_bb * b4
        s00 += r0 * w0 + b0 * x0
        s01 += r0 * w1 + b0 * x1
        s02 += r0 * w2 + b0 * x2
        s03 += r0 * w3 + b0 * x3
        s04 += r0 * w4 + b0 * x4
        s11 += r1 * w1 + b1 * x1
        s12 += r1 * w2 + b1 * x2
        s13 += r1 * w3 + b1 * x3
        s14 += r1 * w4 + b1 * x4
        s22 += b2 * x2
        s23 += b2 * x3
        s24 += b2 * x4
        s33 += r3 * w3 + b3 * x3
        s34 += r3 * w4 + b3 * x4
        s44 += r4 * w4 + b4 * x4
    s = (
        (s00, s01, s02, s03, s04),
        (s01, s11, s12, s13, s14),
        (s02, s12, s22, s23, s24),
        (s03, s13, s23, s33, s34),
        (s04, s14, s24, s34, s44),
    )
    # K_t = Tᵀ S T with T q = (q_s − q_w, θ)
    for a in range(3):
        for b in range(3):
            jac[a, b] += s[a][b]
            jac[a, 3 + b] -= s[a][b]
            jac[3 + a, b] -= s[a][b]
            jac[3 + a, 3 + b] += s[a][b]
        for b in range(2):
            jac[a, 6 + b] -= s[a][3 + b]
            jac[6 + b, a] -= s[3 + b][a]
            jac[3 + a, 6 + b] += s[a][3 + b]
            jac[6 + b, 3 + a] += s[3 + b][a]
    for a in range(2):
        for b in range(2):
            jac[6 + a, 6 + b] += s[3 + a][3 + b]


@njit(**_JIT)
def _ldl(jac, factor) -> None:
    """J = L D Lᵀ, n×n (8 or 10): factor holds L below the diagonal, 1/D on it and L D above
    it (factor[j, i] = L_ij D_j). An inactive DOF has a unit row and column in jac, which
    leaves the rest as the reference's solve on the active submatrix."""
    n = jac.shape[0]
    for j in range(n):
        d = jac[j, j]
        for k in range(j):
            d -= factor[j, k] * factor[k, j]
        inv_d = 1.0 / d
        factor[j, j] = inv_d
        for i in range(j + 1, n):
            x = jac[i, j]
            for k in range(j):
                x -= factor[i, k] * factor[k, j]
            factor[j, i] = x
            factor[i, j] = x * inv_d


@njit(**_JIT)
def _solve(factor, rhs) -> None:
    """rhs ← (L D Lᵀ)⁻¹ rhs, in place."""
    n = rhs.size
    for i in range(n):
        x = rhs[i]
        for k in range(i):
            x -= factor[i, k] * rhs[k]
        rhs[i] = x
    for i in range(n):
        rhs[i] *= factor[i, i]
    for i in range(n - 1, -1, -1):
        x = rhs[i]
        for k in range(i + 1, n):
            x -= factor[k, i] * rhs[k]
        rhs[i] = x


@njit(fastmath=False, **_JIT)
def _drive_kinematics(dt, scal, qva, load, geo, out_scal) -> None:
    """newmark.drive_step_loads' phases, in strict arithmetic like _kinematics: θ_m advances
    with the feed p θ̇_n of the step's start (travel and v_feed follow at acceptance)."""
    v_start = geo[_P] * qva[1, _NUT]
    omega_m = geo[_OMEGA_GAIN] * (2.0 * math.pi * v_start / geo[_LEAD]) * geo[_OMEGA_SHAPE]
    out_scal[_T] = scal[_T] + dt
    out_scal[_PHASE] = scal[_PHASE] + omega_m * dt
    out_scal[_EXC] = scal[_EXC] + load[_OMEGA] * dt
    out_scal[_OFFSET] = scal[_OFFSET]
    out_scal[_DIST] = scal[_DIST] + abs(out_scal[_PHASE] - scal[_PHASE]) * geo[_M_PER_RAD]
    out_scal[_ORIGIN] = scal[_ORIGIN]


@njit(fastmath=False, **_JIT)
def _kinematics(dt, scal, load, geo, out_scal) -> None:
    """advance_kinematics, operation for operation in strict arithmetic (no fastmath), so the
    ball phase, and with it every ball event, is bit for bit the reference's."""
    v_feed = scal[_VFEED] + load[_FEED_ACC] * dt
    v_mid = 0.5 * (scal[_VFEED] + v_feed)
    omega_m = geo[_OMEGA_GAIN] * (2.0 * math.pi * v_mid / geo[_LEAD]) * geo[_OMEGA_SHAPE]
    out_scal[_T] = scal[_T] + dt
    out_scal[_VFEED] = v_feed
    out_scal[_TRAVEL] = scal[_TRAVEL] + v_mid * dt
    out_scal[_PHASE] = scal[_PHASE] + omega_m * dt
    out_scal[_EXC] = scal[_EXC] + load[_OMEGA] * dt
    out_scal[_DIST] = scal[_DIST] + abs(out_scal[_PHASE] - scal[_PHASE]) * geo[_M_PER_RAD]
    out_scal[_ORIGIN] = scal[_ORIGIN]


@njit(**_JIT)
def _newton_matrix(dt, beta, gamma, mass, damp, stiff, mass_c, stiff_c, servo, jac) -> None:
    """jac = M/(βΔt²) + γC/(βΔt) + K_s, the constant part of the Newton matrix (with the
    off-diagonal M and K_s of the drive in servo mode)."""
    n = mass.size
    for i in range(n):
        for k in range(n):
            jac[i, k] = gamma / (beta * dt) * damp[i, k]
            if servo:
                jac[i, k] += mass_c[i, k] / (beta * dt * dt) + stiff_c[i, k]
        jac[i, i] += mass[i] / (beta * dt * dt) + stiff[i]


@njit(fastmath=_FASTMATH, **_JIT)
def _newton_step(
    dt,
    scal,
    qva,
    load,
    geo,
    ints,
    slots,
    deviation,
    wear,
    lead,
    waviness,
    spalls,
    active,
    mass,
    damp,
    stiff,
    mass_c,
    stiff_c,
    frames,
    balls,
    force,
    f_e,
    jac,
    factor,
    out_scal,
    out_qva,
    resid,
    err,
    kept,
) -> int:
    """One step n → n+1 of newmark._newton_step into out_*: the corrections made, or FAILED
    (FAILED_KEPT if it started on a kept factor, so a fresh one may still converge).

    ``kept`` (factor age in steps, its dt) carries the kept Newton factor between steps when
    ints[_REFRESH] > 0; kept[0] < 0 means none is kept."""
    beta, gamma = geo[_BETA], geo[_GAMMA]
    max_it, refresh, servo = ints[_MAX_IT], ints[_REFRESH], ints[_SERVO] != 0
    n_dof = mass.size
    sin_exc = 0.0
    if servo:
        _drive_kinematics(dt, scal, qva, load, geo, out_scal)
        sin_exc = math.sin(out_scal[_EXC])
        # drive_external_force with friction_torques of the start state
        f_e[0] = load[0] + load[3] * sin_exc
        f_e[1] = load[1] + load[4] * sin_exc
        f_e[2] = load[2] + load[5] * sin_exc
        s_m = math.tanh(qva[1, _MOTOR] / geo[_SMOOTH])
        s_n = math.tanh(qva[1, _NUT] / geo[_SMOOTH])
        at_nut = geo[_DRAG] + abs(scal[_AXIAL]) * geo[_P] * geo[_EFF_LOSS]
        f_e[_MOTOR] = load[_TORQUE] + -geo[_COULOMB] * s_m
        f_e[_NUT] = geo[_P] * f_e[2] + -at_nut * s_n
    else:
        _kinematics(dt, scal, load, geo, out_scal)
        # external_force: F_0 + A sin ωt − m a_feed e_z on the worktable
        sin_exc = math.sin(out_scal[_EXC])
        f_e[0] = load[0] + load[3] * sin_exc
        f_e[1] = load[1] + load[4] * sin_exc
        f_e[2] = load[2] + load[5] * sin_exc - geo[_TABLE_MASS] * load[_FEED_ACC]
    tol_r = geo[_TOL_R] * (geo[_PRELOAD] + (abs(f_e[0]) + abs(f_e[1]) + abs(f_e[2])))
    # the nut's position at the step's end (servo mode: its start, like the ball phase)
    nut_position = scal[_ORIGIN] + (scal[_TRAVEL] if servo else out_scal[_TRAVEL])
    _frames(
        geo,
        slots,
        deviation,
        wear,
        lead,
        waviness,
        spalls,
        out_scal[_PHASE],
        out_scal[_DIST],
        nut_position,
        frames,
    )
    n = slots.shape[1]
    q_n, v_n, a_n = qva[0], qva[1], qva[2]
    q, v, a = out_qva[0], out_qva[1], out_qva[2]
    for i in range(n_dof):
        q[i] = (q_n[i] + dt * v_n[i] + 0.5 * dt * dt * a_n[i]) if active[i] else 0.0
    step = np.inf
    r_max = 0.0
    fresh = refresh == 0 or kept[0] < 0 or kept[0] >= refresh or kept[1] != dt
    started_kept = not fresh
    for it in range(max_it + 1):
        for i in range(n_dof):
            a[i] = (q[i] - q_n[i] - dt * v_n[i]) / (beta * dt * dt) - (0.5 / beta - 1.0) * a_n[i]
            v[i] = v_n[i] + dt * ((1.0 - gamma) * a_n[i] + gamma * a[i])
        _contact_force(geo, frames, n, q, balls, force)
        # R = M a + C v + K_s q − F_c − F_e on the active DOFs (0 elsewhere); NaN counts
        r_max = 0.0
        bad = False
        for i in range(n_dof):
            cv = 0.0
            for k in range(n_dof):
                cv += damp[i, k] * v[k]
            if servo:
                for k in range(n_dof):
                    cv += mass_c[i, k] * a[k] + stiff_c[i, k] * q[k]
            r = (
                mass[i] * a[i]
                + cv
                + stiff[i] * q[i]
                - force[i]
                - (f_e[i] if (i < 3 or servo) else 0.0)
            )
            r = r if active[i] else 0.0
            resid[i] = r
            bad |= r != r
            r_max = max(r_max, abs(r))
        if bad:
            r_max = np.nan
        if (step < geo[_TOL_Q] or it == 0) and r_max <= tol_r:
            for i in range(n_dof):
                if not active[i]:
                    a[i] = 0.0
                    v[i] = 0.0
            if servo:
                # newmark._newton_step: θ_n folded into the angle offset
                shift = q[_NUT]
                q[_MOTOR] -= shift
                q[_NUT] = 0.0
                out_scal[_OFFSET] += shift
                out_scal[_TRAVEL] = geo[_P] * out_scal[_OFFSET]
                out_scal[_VFEED] = geo[_P] * v[_NUT]
                out_scal[_AXIAL] = force[2]
            if refresh > 0 and kept[0] >= 0:
                kept[0] += 1
            return it
        if it == max_it:
            break
        if fresh:
            _newton_matrix(dt, beta, gamma, mass, damp, stiff, mass_c, stiff_c, servo, jac)
            _add_tangent(frames, n, balls, jac)
            for i in range(n_dof):
                if not active[i]:
                    for k in range(n_dof):
                        jac[i, k] = jac[k, i] = 0.0
                    jac[i, i] = 1.0
            _ldl(jac, factor)
            if refresh > 0:
                kept[0], kept[1] = 0.0, dt
                fresh = False
        _solve(factor, resid)
        step = 0.0
        bad = False
        for i in range(n_dof):
            q[i] -= resid[i]
            bad |= resid[i] != resid[i]
            step = max(step, abs(resid[i]))
        if bad:
            step = np.nan
    err[_ERR_T], err[_ERR_DT], err[_ERR_R], err[_ERR_STEP] = out_scal[_T], dt, r_max, step
    kept[0] = -1.0
    return FAILED_KEPT if started_kept else FAILED


@njit(**_JIT)
def _advance(
    n_steps,
    dt,
    scal,
    qva,
    load,
    geo,
    ints,
    slots,
    deviation,
    wear,
    lead,
    waviness,
    spalls,
    active,
    mass,
    damp,
    stiff,
    mass_c,
    stiff_c,
    frames,
    balls,
    force,
    f_e,
    jac,
    factor,
    out_scal,
    out_qva,
    resid,
    err,
    kept,
    stack,
):
    """n_steps steps with substep halving (newmark.newmark_step); (status, Newton iterations).

    On NOT_CONVERGED, scal/qva hold the last accepted state and out_qva[0] the last iterate."""
    iters = 0
    for _ in range(n_steps):
        stack[0] = dt
        depth = 1
        while depth > 0:
            depth -= 1
            h = stack[depth]
            it = _newton_step(
                h,
                scal,
                qva,
                load,
                geo,
                ints,
                slots,
                deviation,
                wear,
                lead,
                waviness,
                spalls,
                active,
                mass,
                damp,
                stiff,
                mass_c,
                stiff_c,
                frames,
                balls,
                force,
                f_e,
                jac,
                factor,
                out_scal,
                out_qva,
                resid,
                err,
                kept,
            )
            if it == FAILED_KEPT:
                # the kept factor was stale: retry with a fresh one before halving
                it = _newton_step(
                    h,
                    scal,
                    qva,
                    load,
                    geo,
                    ints,
                    slots,
                    deviation,
                    wear,
                    lead,
                    waviness,
                    spalls,
                    active,
                    mass,
                    damp,
                    stiff,
                    mass_c,
                    stiff_c,
                    frames,
                    balls,
                    force,
                    f_e,
                    jac,
                    factor,
                    out_scal,
                    out_qva,
                    resid,
                    err,
                    kept,
                )
            if it >= 0:
                # accept (element by element: a whole-array copy may allocate)
                for i in range(scal.size):
                    scal[i] = out_scal[i]
                for r in range(3):
                    for i in range(qva.shape[1]):
                        qva[r, i] = out_qva[r, i]
                iters += it
                continue
            if h <= geo[_DT_MIN]:
                return NOT_CONVERGED, iters
            stack[depth] = h / 2
            stack[depth + 1] = h / 2
            depth += 2
    return OK, iters


#: the cascade's cycle compiled: the very function the reference steps (axis/cascade.py)
_cascade_cycle = njit(fastmath=False, **_JIT)(cascade_cycle)


@njit(**_JIT)
def _advance_drive(
    cycles,
    steps_per_cycle,
    dt,
    ref,
    mode,
    torque_ref,
    feedback,
    coef,
    loop,
    result,
    scal,
    qva,
    load,
    geo,
    ints,
    slots,
    deviation,
    wear,
    lead,
    waviness,
    spalls,
    active,
    mass,
    damp,
    stiff,
    mass_c,
    stiff_c,
    frames,
    balls,
    force,
    f_e,
    jac,
    factor,
    out_scal,
    out_qva,
    resid,
    err,
    kept,
    stack,
):
    """Servo mode's output period compiled (backend.drive_cycles, operation for operation):
    each cycle the cascade from the set-point ref = (x0, v0, a) at its start and the feedback,
    then its steps with that torque. Status; result = (torque, velocity error, saturated,
    Newton iterations)."""
    cycle = steps_per_cycle * dt
    iters = 0
    saturated = False
    torque = error = 0.0
    status = OK
    for k in range(cycles):
        tau = k * cycle
        position = (
            feedback[0]
            + feedback[1] * scal[_TRAVEL]
            + feedback[2] * qva[0, 2]
            + feedback[3] * (scal[_OFFSET] + qva[0, _MOTOR])
        )
        torque, _, error, cut = _cascade_cycle(
            coef,
            loop,
            mode,
            ref[0] + ref[1] * tau + 0.5 * ref[2] * tau * tau,
            ref[1] + ref[2] * tau,
            ref[2],
            position,
            qva[1, _MOTOR],
            torque_ref,
        )
        saturated |= cut
        load[_TORQUE] = torque
        status, n = _advance(
            steps_per_cycle,
            dt,
            scal,
            qva,
            load,
            geo,
            ints,
            slots,
            deviation,
            wear,
            lead,
            waviness,
            spalls,
            active,
            mass,
            damp,
            stiff,
            mass_c,
            stiff_c,
            frames,
            balls,
            force,
            f_e,
            jac,
            factor,
            out_scal,
            out_qva,
            resid,
            err,
            kept,
            stack,
        )
        iters += n
        if status != OK:
            break
    result[0], result[1] = torque, error
    result[2], result[3] = 1.0 if saturated else 0.0, iters
    return status


@njit(**_JIT)
def _contact_summary(
    geo,
    slots,
    deviation,
    wear,
    lead,
    waviness,
    spalls,
    q,
    ball_phase,
    distance,
    nut_position,
    frames,
    balls,
    force,
    sections,
) -> None:
    """F_c at q, and per section: loaded balls, |Σ Q n̂_b cos λ|, mean α of the loaded balls
    (α0 for a section without a loaded ball, as contact.section_summary)."""
    _frames(
        geo,
        slots,
        deviation,
        wear,
        lead,
        waviness,
        spalls,
        ball_phase,
        distance,
        nut_position,
        frames,
    )
    _contact_force(geo, frames, slots.shape[1], q, balls, force)
    sections[:, :] = 0.0
    for i in range(slots.shape[1]):
        sec = int(slots[_SL_SEC, i])
        sections[1, sec] += balls[_BL_Q, i] * balls[_BL_NB, i] * geo[_C_LAM]
        if balls[_BL_Q, i] > 0.0:
            sections[0, sec] += 1.0
            sections[2, sec] += math.atan2(slots[_SL_SIGN, i] * balls[_BL_NB, i], balls[_BL_NR, i])
    for sec in range(2):
        sections[1, sec] = abs(sections[1, sec])
        sections[2, sec] = (
            sections[2, sec] / sections[0, sec] if sections[0, sec] > 0 else geo[_ALPHA0]
        )


@njit(**_JIT)
def _force_tangent(
    geo,
    slots,
    deviation,
    wear,
    lead,
    waviness,
    spalls,
    q,
    ball_phase,
    distance,
    nut_position,
    frames,
    balls,
    force,
    tangent,
    with_tangent,
) -> None:
    """F_c and (with_tangent) K_t at q and θ_m, for other integrators of the same equations."""
    _frames(
        geo,
        slots,
        deviation,
        wear,
        lead,
        waviness,
        spalls,
        ball_phase,
        distance,
        nut_position,
        frames,
    )
    _contact_force(geo, frames, slots.shape[1], q, balls, force)
    if with_tangent:
        tangent[:, :] = 0.0
        _add_tangent(frames, slots.shape[1], balls, tangent)


# -- the backend -----------------------------------------------------------------------------------
def kernel_constants(model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(geo, ints, slots): the model's constants as the kernels read them."""
    p = model.params
    g, ip = p.geometry, p.integrator
    geo = np.zeros(_N_GEO)
    geo[_SPACING], geo[_LOADED], geo[_TRANS] = (
        model.spacing,
        model.loaded_angle,
        model.transition_angle,
    )
    geo[_C_LAM], geo[_S_LAM] = math.cos(model.lead_angle), math.sin(model.lead_angle)
    geo[_C_A0], geo[_S_A0], geo[_ALPHA0] = math.cos(g.alpha0), math.sin(g.alpha0), g.alpha0
    geo[_PITCH_R], geo[_GROOVE_OFF], geo[_LEAD] = (
        g.pitch_radius,
        g.screw_groove_radius - g.ball_radius,
        g.lead,
    )
    geo[_DELTA0], geo[_A0], geo[_K_HERTZ] = model.delta0, model.a0, model.k_hertz
    # ω_m = slip · 0.5 · ω_s · (1 − r_b cos α0 / r_p), kinematics.ball_centre_speed's order
    geo[_OMEGA_GAIN] = p.contact.slip_factor * 0.5
    geo[_OMEGA_SHAPE] = 1.0 - g.ball_radius * math.cos(g.alpha0) / g.pitch_radius
    geo[_TABLE_MASS], geo[_PRELOAD] = g.table_mass, model.preload_force
    geo[_BETA], geo[_GAMMA], geo[_TOL_Q], geo[_TOL_R] = (
        ip.beta,
        ip.gamma,
        ip.tol_displacement,
        ip.tol_residual,
    )
    geo[_DT_MIN] = ip.dt / 2**ip.max_halvings
    n = model.n_slots
    geo[_PHASE_L], geo[_PHASE_R] = model.section_phase[0], model.section_phase[n]
    geo[_INV_TRANS] = 1.0 / model.transition_angle if model.transition_angle > 0 else 0.0
    geo[_Z_PER_RAD] = g.lead / (2.0 * math.pi)
    geo[_M_PER_RAD] = model.metres_per_rad
    tables = model.imperfections
    geo[_N_CIRCUIT] = tables.balls_per_circuit if tables.scatter or tables.ball_spalled else 0.0
    geo[_WORN] = 1.0 if tables.worn else 0.0
    geo[_LEAD_ERR] = 1.0 if tables.lead_error else 0.0
    geo[_WAVY_S], geo[_WAVY_N] = (1.0 if wavy else 0.0 for wavy in tables.wavy)
    geo[_SPALLED] = 1.0 if tables.spalled else 0.0
    angle = np.concatenate([model.ball_index, model.ball_index]) * model.spacing
    off_b = (g.screw_groove_radius - g.ball_radius) * model.section_sign * math.sin(g.alpha0)
    slots = np.ascontiguousarray(
        np.stack(
            [
                angle,
                np.cos(angle),
                np.sin(angle),
                model.section_sign,
                model.section_start + off_b * math.cos(model.lead_angle),
                off_b,
                np.concatenate([np.zeros(n), np.ones(n)]),
                np.concatenate([model.ball_index, model.ball_index]),
            ]
        )
    )
    d = model.drive
    if d is not None:
        geo[_P], geo[_DRAG], geo[_EFF_LOSS] = d.lead_per_rad, d.preload_drag, d.efficiency_loss
        geo[_COULOMB], geo[_SMOOTH] = d.coulomb, d.smoothing
    ints = np.array([ip.max_iterations, 0, 0 if d is None else 1], dtype=np.int64)
    return geo, ints, slots


def kernel_waviness(waviness: np.ndarray, spacing: float) -> np.ndarray:
    """The waviness table (surface, (k, a, p), K) with two more rows, θ = kΔφ and 2 cos θ: the
    step from one slot to the next (_add_waviness)."""
    step = waviness[:, 0] * spacing
    return np.ascontiguousarray(
        np.concatenate([waviness, step[:, None], 2.0 * np.cos(step)[:, None]], axis=1)
    )


def constant_frames(geo: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """The frames array with its constant rows set: b_z, and d0_i = (A0 + δ0)(cos α0, s_η sin α0)
    (_frames sets d0_i anew with every step where the preload wears)."""
    frames = np.zeros((_N_FR, slots.shape[1]))
    radius0 = geo[_A0] + geo[_DELTA0]
    frames[_FR_D0R] = radius0 * geo[_C_A0]
    frames[_FR_D0B] = radius0 * slots[_SL_SIGN] * geo[_S_A0]
    frames[_FR_B2] = geo[_C_LAM]
    return frames


class FastBackend:
    """The compiled StepBackend (numba). One instance per thread: it owns its work arrays."""

    name = "fast"

    def __init__(self, model: Model, tangent_refresh: int = 0) -> None:
        if not supports(model):
            raise ValueError(
                "the fast backend does not implement recirculation.release = "
                "'neighbour'; use the reference backend"
            )
        if tangent_refresh < 0:
            raise ValueError(f"tangent_refresh = {tangent_refresh} must be ≥ 0")
        self.model = model
        self.tangent_refresh = tangent_refresh
        self._geo, self._ints, self._slots = kernel_constants(model)
        self._active = model.active.copy()
        self._ints[_REFRESH] = tangent_refresh
        n_balls = self._slots.shape[1]
        n = model.n_dof
        self._frames = constant_frames(self._geo, self._slots)
        tables = model.imperfections
        # the table runs on by a section's slots, so slot j holds ball first + j unwrapped
        self._deviation = np.ascontiguousarray(
            np.concatenate([tables.deviation, tables.deviation[:, : n_balls // 2]], axis=1)
        )
        self._wear = np.ascontiguousarray(tables.wear)
        self._lead = np.ascontiguousarray(tables.lead)
        self._waviness = kernel_waviness(tables.waviness, model.spacing)
        self._spalls = np.ascontiguousarray(
            tables.spalls if tables.spalled else np.zeros((0, N_SP))
        )
        self._balls = np.zeros((5, n_balls))
        self._force = np.zeros(n)  # F_c; the drive DOFs' entries stay 0
        self._f_e = np.zeros(n)
        self._jac = np.zeros((n, n))
        self._factor = np.zeros((n, n))
        self._scal, self._out_scal = np.zeros(_N_SCAL), np.zeros(_N_SCAL)
        self._qva, self._out_qva = np.zeros((3, n)), np.zeros((3, n))
        self._resid = np.zeros(n)
        self._load = np.zeros(9)
        self._err = np.zeros(4)
        self._kept = np.array([-1.0, 0.0])
        self._stack = np.zeros(model.params.integrator.max_halvings + 2)
        self._sections = np.zeros((3, 2))
        self._kept_for: AxisMatrices | None = None  # the matrices of the kept factor
        self._mck: tuple[np.ndarray, ...] = ()  # their M, C, K_s as contiguous arrays
        self._returned: IntegratorState | None = None  # the state the work arrays hold
        self._ref, self._feedback = np.zeros(3), np.zeros(4)  # advance_drive's inputs
        self._drive_result = np.zeros(4)

    def _take(
        self, matrices: AxisMatrices, state: IntegratorState, load: BlockLoad
    ) -> tuple[Any, ...]:
        """Load state, load and matrices into the work arrays; the arrays a kernel steps."""
        if state is not self._returned:  # else the work arrays hold it already (the usual)
            self._scal[:] = (
                state.t,
                state.ball_phase,
                state.excitation_phase,
                state.travel,
                state.feed_velocity,
                state.axial_force,
                state.angle_offset,
                state.distance,
                state.origin,
            )
            self._qva[0], self._qva[1], self._qva[2] = state.q, state.v, state.a
        self._returned = None  # the work arrays change now
        self._load[0:3], self._load[3:6] = load.force, load.amplitude
        self._load[_OMEGA], self._load[_FEED_ACC] = load.omega, load.feed_acceleration
        self._load[_TORQUE] = load.motor_torque
        if matrices is not self._kept_for:  # new M, C, K_s: no kept factor
            self._kept[0], self._kept_for = -1.0, matrices
            n = self.model.n_dof
            self._mck = tuple(
                np.ascontiguousarray(m, float)
                for m in (
                    matrices.mass,
                    matrices.damping,
                    matrices.stiffness,
                    np.zeros((n, n)) if matrices.mass_coupling is None else matrices.mass_coupling,
                    np.zeros((n, n))
                    if matrices.stiffness_coupling is None
                    else matrices.stiffness_coupling,
                )
            )
        return (
            self._scal,
            self._qva,
            self._load,
            self._geo,
            self._ints,
            self._slots,
            self._deviation,
            self._wear,
            self._lead,
            self._waviness,
            self._spalls,
            self._active,
            *self._mck,
            self._frames,
            self._balls,
            self._force,
            self._f_e,
            self._jac,
            self._factor,
            self._out_scal,
            self._out_qva,
            self._resid,
            self._err,
            self._kept,
            self._stack,
        )

    def _state(self, status: int) -> IntegratorState:
        """The work arrays' state after a kernel (ConvergenceError if it did not converge)."""
        if status != OK:
            raise ConvergenceError(self._failure_message())
        s = self._scal
        self._returned = IntegratorState(
            t=float(s[_T]),
            q=self._qva[0].copy(),
            v=self._qva[1].copy(),
            a=self._qva[2].copy(),
            ball_phase=float(s[_PHASE]),
            excitation_phase=float(s[_EXC]),
            travel=float(s[_TRAVEL]),
            feed_velocity=float(s[_VFEED]),
            axial_force=float(s[_AXIAL]),
            angle_offset=float(s[_OFFSET]),
            distance=float(s[_DIST]),
            origin=float(s[_ORIGIN]),
        )
        return self._returned

    def advance(
        self,
        matrices: AxisMatrices,
        state: IntegratorState,
        load: BlockLoad,
        n_steps: int,
        dt: float,
    ) -> tuple[IntegratorState, int]:
        """n_steps Newmark–Newton steps in one compiled call."""
        status, iters = _advance(int(n_steps), float(dt), *self._take(matrices, state, load))
        return self._state(status), int(iters)

    def advance_drive(
        self,
        matrices: AxisMatrices,
        state: IntegratorState,
        load: BlockLoad,
        drive: DriveCycles,
        dt: float,
    ) -> tuple[IntegratorState, DrivePeriod]:
        """Servo mode's output period, cascade and steps, in one compiled call."""
        self._ref[:] = (drive.position, drive.velocity, drive.acceleration)
        self._feedback[:] = drive.feedback
        status = _advance_drive(
            int(drive.cycles),
            int(drive.steps_per_cycle),
            float(dt),
            self._ref,
            int(drive.mode),
            float(drive.torque),
            self._feedback,
            drive.coefficients,
            drive.loop,
            self._drive_result,
            *self._take(matrices, state, load),
        )
        r = self._drive_result
        return self._state(status), DrivePeriod(float(r[0]), float(r[1]), bool(r[2]), int(r[3]))

    def _failure_message(self) -> str:
        """newmark._newton_step's message, from the kernel's error report."""
        e = self._err
        names = ", ".join(f"{n}={x:.6g}" for n, x in zip(self.model.dof_names, self._out_qva[0]))
        return (
            f"Newton did not converge at t = {e[_ERR_T]:.9g} s (dt = {e[_ERR_DT]:.3g} s) "
            f"after {int(self._ints[_MAX_IT])} iterations: residual {e[_ERR_R]:.3g} N, "
            f"last |Δq| {e[_ERR_STEP]:.3g} m; state {names}"
        )

    def contact_force(
        self,
        q: np.ndarray,
        ball_phase: float,
        with_tangent: bool = False,
        distance: float = 0.0,
        nut_position: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """F_c (8,) and, if asked, K_t (8, 8) at q, θ_m, the run's nut travel [m] and the nut's
        position from the fixed end [m] (new arrays), compiled."""
        _force_tangent(
            self._geo,
            self._slots,
            self._deviation,
            self._wear,
            self._lead,
            self._waviness,
            self._spalls,
            np.ascontiguousarray(q, float),
            float(ball_phase),
            float(distance),
            float(nut_position),
            self._frames,
            self._balls,
            self._force,
            self._jac,
            with_tangent,
        )
        return (
            self._force[:N_DOF].copy(),
            self._jac[:N_DOF, :N_DOF].copy() if with_tangent else None,
        )

    def contact(
        self, q: np.ndarray, ball_phase: float, distance: float = 0.0, nut_position: float = 0.0
    ) -> ContactSummary:
        """Contact resultants at q, θ_m, the run's nut travel [m] and the nut's position [m]
        (backend.ReferenceBackend.contact, compiled)."""
        _contact_summary(
            self._geo,
            self._slots,
            self._deviation,
            self._wear,
            self._lead,
            self._waviness,
            self._spalls,
            np.ascontiguousarray(q, float),
            float(ball_phase),
            float(distance),
            float(nut_position),
            self._frames,
            self._balls,
            self._force,
            self._sections,
        )
        sec = self._sections
        return ContactSummary(
            force=self._force[:N_DOF].copy(),
            loaded_balls=(int(sec[0, 0]), int(sec[0, 1])),
            axial_load=(float(sec[1, 0]), float(sec[1, 1])),
            mean_contact_angle=(float(sec[2, 0]), float(sec[2, 1])),
        )
