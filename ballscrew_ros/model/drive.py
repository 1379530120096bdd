# SPDX-License-Identifier: Apache-2.0
"""The drive behind the screw in ``drive.model = servo`` (docs/model.md "Drive"): the motor rotor
θ_m and the screw's rotation at the nut θ_n as two more DOFs, the coupling and the screw's
torsion between them, the lead coupling to the worktable, and the friction torques.

Coordinates: q = [x_w, y_w, z_w, x_s, y_s, z_s, θx, θy, θ_m, θ_n], with θ_m and θ_n absolute
rotations from the start and z_w the worktable's deviation from the nut travel the screw's
rotation at the nut gives, p θ_n (p = P_h/2π). The worktable is then at Z = Z_0 + p θ_n + z_w,
and the ball approach, which depends on the screw groove's axial place relative to the nut,
z_s + p θ_n − (Z − Z_0) = z_s − z_w, is the one of MODEL.md §4 unchanged: the lead coupling is
in the coordinates. It shows in the mass matrix (the worktable's ½ m (p θ̇_n + ż_w)²) and in the
external force (F_z does work on Z, so p F_z acts on θ_n); eliminating it gives the screw's
torque T = p F_axial.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np

from ballscrew_ros.params import ModelParams

#: names of the two drive DOFs, appended to model.build.DOF_NAMES in servo mode
DRIVE_DOF_NAMES = ("theta_m", "theta_n")
MOTOR, NUT = 8, 9  # their indices in q
#: the preload drag coefficient of the catalogue form K = 0.05 tan(λ)^-1/2 (THK)
PRELOAD_DRAG_GAIN = 0.05


@dataclass(frozen=True)
class DriveConstants:
    """What the drive equations need, in SI units (derived once from the parameters)."""

    lead_per_rad: float  # p = P_h / 2π [m/rad]
    motor_inertia: float  # J_m [kg m²]
    screw_inertia: float  # J_sc = ρ J_p L, the whole screw about its axis [kg m²]
    torsional_rigidity: float  # G J_p [N m²], G = E / 2(1 + ν), J_p = π d⁴/32
    coupling_stiffness: float  # k_c [N m/rad]
    coupling_damping: float  # c_c [N m s/rad]
    viscous: float  # c_v at the motor [N m s/rad]
    coulomb: float  # T_c at the motor [N m]
    preload_drag: float  # T_p = K F_p p [N m]
    efficiency_loss: float  # 1/η − 1 of the forward efficiency η
    smoothing: float  # ω_ε [rad/s]
    torque_limit: float  # [N m]
    torque_constant: float  # K_t [N m/A]

    def torsional_stiffness(self, xi: float, length: float) -> float:
        """k_θ = (1/k_c + ξL/(G J_p))⁻¹: coupling in series with the screw's torsion from the
        motor end (the fixed bearing, z = 0) to the nut, which softens as the nut moves away."""
        return 1.0 / (1.0 / self.coupling_stiffness + xi * length / self.torsional_rigidity)

    def inertias(self, xi: float) -> tuple[float, float]:
        """(J_1, J_2) on θ_m and θ_n: the twisted length ξL lumped half to each end, the screw
        beyond the nut turning with θ_n: J_1 = J_m + J_sc ξ/2, J_2 = J_sc (1 − ξ/2)."""
        return (
            self.motor_inertia + 0.5 * xi * self.screw_inertia,
            self.screw_inertia * (1.0 - 0.5 * xi),
        )

    def total_inertia(self, table_mass: float) -> float:
        """J_total = J_m + J_sc + m p², everything reflected to the motor shaft [kg m²]."""
        return self.motor_inertia + self.screw_inertia + table_mass * self.lead_per_rad**2


@overload
def motor_current(torque: float, torque_constant: float) -> float: ...
@overload
def motor_current(torque: np.ndarray, torque_constant: float) -> np.ndarray: ...
def motor_current(torque: float | np.ndarray, torque_constant: float) -> float | np.ndarray:
    """I_m = T_m / K_t [A] (the torque constant's definition, T = K_t I, as servo motor
    catalogues give it); of a torque or an array of torques [N m]."""
    return torque / torque_constant


def forward_efficiency(lead_angle: float, rolling_friction: float) -> float:
    """η = (1 − μ tan λ)/(1 + μ/tan λ): rotation into thrust, μ the rolling friction
    coefficient (THK ball screw catalogue, "efficiency"; = tan λ / tan(λ + ρ) to first order)."""
    t = math.tan(lead_angle)
    return (1.0 - rolling_friction * t) / (1.0 + rolling_friction / t)


def preload_drag_torque(
    lead_angle: float, preload_force: float, lead: float, scale: float
) -> float:
    """T_p = K F_p P_h/2π with K = 0.05 tan(λ)^-1/2 (THK catalogue, preload torque), × scale."""
    return (
        scale
        * PRELOAD_DRAG_GAIN
        / math.sqrt(math.tan(lead_angle))
        * preload_force
        * lead
        / (2.0 * math.pi)
    )


def drive_constants(params: ModelParams, lead_angle: float, preload_force: float) -> DriveConstants:
    """The drive constants of a parameter tree (screw inertia and torsion from shaft.diameter
    and the material, like EA and EI)."""
    d, g, mat = params.drive, params.geometry, params.material
    polar = math.pi * params.shaft.diameter**4 / 32.0  # J_p
    shear = mat.youngs_modulus / (2.0 * (1.0 + mat.poisson_ratio))  # G
    return DriveConstants(
        lead_per_rad=g.lead / (2.0 * math.pi),
        motor_inertia=d.motor_inertia,
        screw_inertia=mat.density * polar * g.screw_length,
        torsional_rigidity=shear * polar,
        coupling_stiffness=d.coupling_stiffness,
        coupling_damping=d.coupling_damping,
        viscous=d.friction_viscous,
        coulomb=d.friction_coulomb,
        preload_drag=preload_drag_torque(
            lead_angle, preload_force, g.lead, d.friction_preload_scale
        ),
        efficiency_loss=1.0 / forward_efficiency(lead_angle, d.friction_rolling) - 1.0,
        smoothing=d.friction_smoothing,
        torque_limit=d.torque_limit,
        torque_constant=d.torque_constant,
    )


def friction_torques(
    drive: DriveConstants, motor_speed: float, nut_speed: float, axial_force: float
) -> tuple[float, float]:
    """(on θ_m, on θ_n) [N m], each against its rotation, smoothed through standstill by
    tanh(ω/ω_ε): the motor's Coulomb torque T_c (its viscous c_v is in C), and at the nut the
    preload drag T_p plus the efficiency loss |F_axial| p (1/η − 1), F_axial the contact force on
    the worktable. Evaluated at the start of each Newmark step (explicit)."""
    s_m = math.tanh(motor_speed / drive.smoothing)
    s_n = math.tanh(nut_speed / drive.smoothing)
    at_nut = drive.preload_drag + abs(axial_force) * drive.lead_per_rad * drive.efficiency_loss
    return -drive.coulomb * s_m, -at_nut * s_n
