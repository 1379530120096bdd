# SPDX-License-Identifier: Apache-2.0
"""Equations of motion (MODEL.md §6, Eqs. 30–32): M q̈ + C q̇ + K_s(ξ) q = F_c(q, t) + F_e(t)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballscrew_ros.model.build import N_DOF, Model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.shaft import shaft_stiffness


@dataclass(frozen=True)
class DampingCoefficients:
    """c_x = c_y, c_z [N·s/m] and c_θ [N·m·s/rad] (MODEL.md §6, [C])."""

    radial: float
    axial: float
    rotational: float


@dataclass(frozen=True)
class AxisMatrices:
    """M (diagonal), C (8×8) and K_s (diagonal) at one nut position ξ."""

    xi: float
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray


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
    return DampingCoefficients(radial=p.damping.radial_ratio * c_z, axial=c_z,
                               rotational=p.damping.rotational_ratio * c_z)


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
        c[s_dof, s_dof] += 2.0 * c_i       # relative damper + shaft-to-ground damper
    c[6, 6] = c[7, 7] = damping.rotational
    return AxisMatrices(xi=xi, mass=mass, damping=c, stiffness=stiffness)


def external_force(force: np.ndarray, amplitude: np.ndarray, excitation_phase: float,
                   feed_acceleration: float, table_mass: float) -> np.ndarray:
    """F_e = F_0 + A sin(ωt) on the worktable, with ωt = ∫ω dt, plus the inertial load −m a_feed
    of the nominal feed motion along z (the DOFs are deviations from it; beyond the paper)."""
    f = np.zeros(N_DOF)
    f[0:3] = force + amplitude * math.sin(excitation_phase)
    f[2] -= table_mass * feed_acceleration
    return f
