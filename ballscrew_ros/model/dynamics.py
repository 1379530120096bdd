# SPDX-License-Identifier: Apache-2.0
"""Equations of motion (MODEL.md §6, Eqs. 30–32): M q̈ + C q̇ + K_s(ξ) q = F_c(q, t) + F_e(t)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballscrew_ros.model.build import N_DOF, Model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.drive import MOTOR, NUT
from ballscrew_ros.model.shaft import shaft_stiffness


@dataclass(frozen=True)
class DampingCoefficients:
    """c_x = c_y, c_z [N·s/m] and c_θ [N·m·s/rad] (MODEL.md §6, [C])."""

    radial: float
    axial: float
    rotational: float


@dataclass(frozen=True)
class AxisMatrices:
    """M (diagonal), C (n×n) and K_s (diagonal) at one nut position ξ; in servo mode also the
    off-diagonal parts of M (the worktable's lead coupling m p) and of K_s (the torsion spring
    between θ_m and θ_n), each n×n with a zero diagonal (None in kinematic mode)."""

    xi: float
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    mass_coupling: np.ndarray | None = None
    stiffness_coupling: np.ndarray | None = None

    def full_mass(self) -> np.ndarray:
        """M as an n×n matrix."""
        m = np.diag(self.mass)
        return m if self.mass_coupling is None else m + self.mass_coupling

    def full_stiffness(self) -> np.ndarray:
        """K_s as an n×n matrix."""
        k = np.diag(self.stiffness)
        return k if self.stiffness_coupling is None else k + self.stiffness_coupling


def nut_axial_stiffness(model: Model) -> float:
    """K_t,zz of the nut at preload (q = 0, ball phase 0): the linearised contact stiffness."""
    state = contact_state(model, ball_frames(model, 0.0), np.zeros(N_DOF))
    assert state.tangent is not None
    return float(state.tangent[2, 2])


def damping_coefficients(model: Model, xi: float) -> DampingCoefficients:
    """c_z = 2ζ √(k_eq m), k_eq = (1/K_t,zz + 1/k_z)⁻¹ at the preload; c_x = c_y = r c_z; c_θ  (§6).

    The dampers are the machine's, not the model's: the single-DOF model without shaft
    deformation keeps the c_z of the same axis (k_z in series), so switching the model changes
    the stiffness and nothing else (this reproduces MODEL.md §8's jump ranges)."""
    p = model.params
    k_z = shaft_stiffness(xi, model.section, p.shaft.support)[0]
    k_eq = 1.0 / (1.0 / nut_axial_stiffness(model) + 1.0 / k_z)
    c_z = 2.0 * p.damping.zeta * math.sqrt(k_eq * p.geometry.table_mass)
    return DampingCoefficients(
        radial=p.damping.radial_ratio * c_z, axial=c_z, rotational=p.damping.rotational_ratio * c_z
    )


def shaft_masses(model: Model, xi: float) -> tuple[float, float, float]:
    """(m_sz, m_sx = m_sy, J_s): Rayleigh equivalents at ξ, or the given values  (§6, [C])."""
    s = model.params.shaft
    if s.masses == "given":
        return s.mass_axial, s.mass_lateral, s.inertia_tilt
    return model.mass_table.masses(xi)


def axis_matrices(model: Model, xi: float, damping: DampingCoefficients) -> AxisMatrices:
    """M = diag(m, m, m, m_sx, m_sy, m_sz, J_s, J_s), K_s = diag(0, 0, 0, k_x, k_y, k_z, k_θ, k_θ),
    C = relative dampers worktable ↔ screw + shaft-to-ground dampers + c_θ  (Eqs. 30–32)."""
    m = model.params.geometry.table_mass
    m_sz, m_sx, j_s = shaft_masses(model, xi)
    k_z, k_x, k_t = shaft_stiffness(xi, model.section, model.params.shaft.support)
    mass = np.array([m, m, m, m_sx, m_sx, m_sz, j_s, j_s])
    stiffness = np.array([0.0, 0.0, 0.0, k_x, k_x, k_z, k_t, k_t])
    c = np.zeros((N_DOF, N_DOF))
    for w, s_dof, c_i in ((0, 3, damping.radial), (1, 4, damping.radial), (2, 5, damping.axial)):
        c[w, w] += c_i
        c[w, s_dof] -= c_i
        c[s_dof, w] -= c_i
        c[s_dof, s_dof] += 2.0 * c_i  # relative damper + shaft-to-ground damper
    c[6, 6] = c[7, 7] = damping.rotational
    if model.drive is None:
        return AxisMatrices(xi=xi, mass=mass, damping=c, stiffness=stiffness)
    return _with_drive(model, xi, mass, c, stiffness)


def _with_drive(
    model: Model, xi: float, mass: np.ndarray, c8: np.ndarray, stiffness: np.ndarray
) -> AxisMatrices:
    """The servo mode's 10×10 matrices (docs/model.md "Drive"): T = ½ m (p θ̇_n + ż_w)² adds
    m p² to θ_n and m p between z_w and θ_n; k_θ(ξ) and c_c between θ_m and θ_n; c_v from θ_m
    to ground."""
    d = model.drive
    assert d is not None
    n = model.n_dof
    p = d.lead_per_rad
    m = model.params.geometry.table_mass
    j_1, j_2 = d.inertias(xi)
    k_t = d.torsional_stiffness(xi, model.params.geometry.screw_length)
    mass = np.concatenate([mass, [j_1, j_2 + m * p * p]])
    stiffness = np.concatenate([stiffness, [k_t, k_t]])
    mass_coupling = np.zeros((n, n))
    mass_coupling[2, NUT] = mass_coupling[NUT, 2] = m * p
    stiffness_coupling = np.zeros((n, n))
    stiffness_coupling[MOTOR, NUT] = stiffness_coupling[NUT, MOTOR] = -k_t
    c = np.zeros((n, n))
    c[:N_DOF, :N_DOF] = c8
    c[MOTOR, MOTOR] = d.coupling_damping + d.viscous
    c[NUT, NUT] = d.coupling_damping
    c[MOTOR, NUT] = c[NUT, MOTOR] = -d.coupling_damping
    return AxisMatrices(
        xi=xi,
        mass=mass,
        damping=c,
        stiffness=stiffness,
        mass_coupling=mass_coupling,
        stiffness_coupling=stiffness_coupling,
    )


def external_force(
    force: np.ndarray,
    amplitude: np.ndarray,
    excitation_phase: float,
    feed_acceleration: float,
    table_mass: float,
) -> np.ndarray:
    """F_e = F_0 + A sin(ωt) on the worktable, with ωt = ∫ω dt, plus the inertial load −m a_feed
    of the nominal feed motion along z (the DOFs are deviations from it; beyond the paper)."""
    f = np.zeros(N_DOF)
    f[0:3] = force + amplitude * math.sin(excitation_phase)
    f[2] -= table_mass * feed_acceleration
    return f


def drive_external_force(
    table_force: np.ndarray, lead_per_rad: float, motor_torque: float, friction: tuple[float, float]
) -> np.ndarray:
    """Servo mode's F_e (10): F_0 + A sin ωt on the worktable (no imposed feed motion, so no
    −m a_feed), p F_z on θ_n (F_z does work on Z = Z_0 + p θ_n + z_w), the motor torque and the
    friction torques (model.drive.friction_torques) on θ_m and θ_n."""
    f = np.zeros(N_DOF + 2)
    f[0:3] = table_force
    f[MOTOR] = motor_torque + friction[0]
    f[NUT] = lead_per_rad * table_force[2] + friction[1]
    return f
