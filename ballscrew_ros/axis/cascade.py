# SPDX-License-Identifier: Apache-2.0
"""The CNC drive's cascade control in servo mode (docs/model.md "Drive", "Cascade servo"):
position loop (gain K_v), velocity loop (PI on the motor speed), torque (current) loop as a
first-order lag, torque limit; discrete at the drive's sample time ``cycle``, as a real drive.

Pure and ROS-free: :class:`CascadeServo` is called once per cycle with the set-point and the
feedback of that instant and returns the motor torque held over the next cycle, so it is tested
on a synthetic clock (test/axis/test_cascade.py) and the Session drives it the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballscrew_ros.params import ParameterError

#: the two position feedbacks: semi-closed (motor encoder) or full-closed (linear scale)
FEEDBACKS = ("motor_encoder", "linear_scale")


@dataclass(frozen=True)
class CascadeSettings:
    """The node's servo.* loop settings (SI): K_v [1/s], velocity-loop gain K_p [N m s/rad] and
    integral time T_i [s] (0 = no integral action), current-loop bandwidth [Hz], velocity and
    acceleration feedforward (0–1), the position feedback and the sample time [s]."""

    kv: float
    velocity_gain: float
    velocity_integral_time: float
    current_loop_bandwidth: float
    velocity_feedforward: float
    acceleration_feedforward: float
    feedback: str
    cycle: float

    def check(self) -> None:
        """ParameterError naming a setting out of range."""
        for name in ("kv", "velocity_gain", "current_loop_bandwidth", "cycle"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(f"servo.{name} = {value!r} must be a finite number > 0")
        if not (math.isfinite(self.velocity_integral_time) and self.velocity_integral_time >= 0):
            raise ParameterError(
                f"servo.velocity_integral_time = "
                f"{self.velocity_integral_time!r} must be ≥ 0 "
                "(0 = no integral action)"
            )
        for name in ("velocity_feedforward", "acceleration_feedforward"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 1.0):
                raise ParameterError(f"servo.{name} = {value!r} must be in [0, 1]")
        if self.feedback not in FEEDBACKS:
            raise ParameterError(
                f"servo.feedback = {self.feedback!r} is not one of {', '.join(FEEDBACKS)}"
            )


@dataclass(frozen=True)
class DriveOutput:
    """One cycle's result: the motor torque held over the next cycle [N m] (the current loop's
    output), the torque the loops asked for before the limit, the velocity error [rad/s] and
    whether the torque limit cut the command."""

    torque: float
    torque_command: float
    velocity_error: float
    saturated: bool


#: the loop a cycle runs (cascade_cycle's ``mode``): position, velocity or torque (current) loop
POSITION_LOOP, VELOCITY_LOOP, TORQUE_LOOP = 0, 1, 2
#: the cascade's constants as cascade_cycle reads them (CascadeServo.coefficients)
(C_KV, C_KP, C_TI, C_LAG, C_VFF, C_AFF, C_INERTIA, C_LEAD, C_TMAX, C_CYCLE) = range(10)
#: its state (CascadeServo.loop): ∫ e_ω dt [rad] and the current loop's output [N m]
L_INTEGRAL, L_TORQUE = 0, 1


def cascade_cycle(
    coef: np.ndarray,
    loop: np.ndarray,
    mode: int,
    x_ref: float,
    v_ref: float,
    a_ref: float,
    position: float,
    motor_speed: float,
    torque_ref: float,
) -> tuple[float, float, float, bool]:
    """One drive cycle of the cascade on its arrays: (torque held over the next cycle, torque
    asked before the limit, velocity error [rad/s], whether the limit cut). Plain arithmetic on
    floats and two arrays, so the compiled fast path runs this very function in its loop over
    the cycles of an output period (solvers/fast.py) and both backends step the same loops.

    - position loop: v* = K_v (x_ref − x) + k_v v_ref [m/s], then the velocity loop at v*/p;
    - velocity loop: T* = K_p (e + ∫e dt / T_i) + k_a J_total a_ref / p, e = ω* − ω (ω* =
      v_ref/p in velocity mode), limited to ±T_max; the integral holds while the limit cuts in
      the direction of e (anti-windup);
    - torque loop: the command within ±T_max; the integral preset to the torque (bumpless);
    - then the current loop, exact for a first-order lag: T += (1 − e^{−ω_c T_s})(T* − T).
    """
    t_max = coef[C_TMAX]
    ti = coef[C_TI]
    if mode == TORQUE_LOOP:
        limited = max(-t_max, min(t_max, torque_ref))
        loop[L_TORQUE] += coef[C_LAG] * (limited - loop[L_TORQUE])
        loop[L_INTEGRAL] = loop[L_TORQUE] * ti / coef[C_KP] if ti > 0.0 else 0.0
        return loop[L_TORQUE], torque_ref, 0.0, limited != torque_ref
    if mode == POSITION_LOOP:
        v_cmd = coef[C_KV] * (x_ref - position) + coef[C_VFF] * v_ref
        speed_ref = v_cmd / coef[C_LEAD]
    else:
        speed_ref = v_ref / coef[C_LEAD]
    error = speed_ref - motor_speed
    integral = loop[L_INTEGRAL] + error * coef[C_CYCLE]
    feedforward = coef[C_AFF] * coef[C_INERTIA] * a_ref / coef[C_LEAD]
    wanted = coef[C_KP] * (error + (integral / ti if ti > 0.0 else 0.0)) + feedforward
    limited = max(-t_max, min(t_max, wanted))
    saturated = limited != wanted
    if not saturated or (wanted > 0.0) != (error > 0.0):
        loop[L_INTEGRAL] = integral if ti > 0.0 else 0.0
    loop[L_TORQUE] += coef[C_LAG] * (limited - loop[L_TORQUE])
    return loop[L_TORQUE], wanted, error, saturated


class CascadeServo:
    """Position → velocity → torque cascade of one drive.

    Units at the loops: positions and velocities of the worktable in m and m/s (the position
    loop), the motor in rad/s and N m (the velocity and torque loops); ``lead_per_rad`` = P_h/2π
    converts. ``total_inertia`` (J_total reflected to the motor) scales the acceleration
    feedforward, T_ff = k_a J_total a_ref / p. The loops' state lives in ``loop`` and their
    constants in ``coefficients`` (cascade_cycle's arrays), which the fast path steps in place.
    """

    def __init__(
        self,
        settings: CascadeSettings,
        lead_per_rad: float,
        total_inertia: float,
        torque_limit: float,
    ) -> None:
        settings.check()
        self.settings = settings
        self.lead_per_rad = lead_per_rad
        self.total_inertia = total_inertia
        self.torque_limit = torque_limit
        s = settings
        coef = np.zeros(10)
        coef[C_KV], coef[C_KP], coef[C_TI] = s.kv, s.velocity_gain, s.velocity_integral_time
        coef[C_LAG] = 1.0 - math.exp(-2.0 * math.pi * s.current_loop_bandwidth * s.cycle)
        coef[C_VFF], coef[C_AFF] = s.velocity_feedforward, s.acceleration_feedforward
        coef[C_INERTIA], coef[C_LEAD] = total_inertia, lead_per_rad
        coef[C_TMAX], coef[C_CYCLE] = torque_limit, s.cycle
        self.coefficients = coef
        self.loop = np.zeros(2)

    @property
    def integral(self) -> float:
        """∫ e_ω dt [rad]."""
        return float(self.loop[L_INTEGRAL])

    @property
    def torque(self) -> float:
        """The current loop's output [N m]."""
        return float(self.loop[L_TORQUE])

    def preset(self, torque: float) -> None:
        """Start bumpless at ``torque`` (a holding torque at standstill): the integral gives it
        at zero velocity error, and the current loop holds it."""
        s = self.settings
        self.loop[L_TORQUE] = torque
        self.loop[L_INTEGRAL] = (
            torque * s.velocity_integral_time / s.velocity_gain
            if s.velocity_integral_time > 0.0
            else 0.0
        )

    def cycle(
        self,
        mode: int,
        x_ref: float = 0.0,
        v_ref: float = 0.0,
        a_ref: float = 0.0,
        position: float = 0.0,
        motor_speed: float = 0.0,
        torque_ref: float = 0.0,
    ) -> DriveOutput:
        """One cycle in ``mode`` (POSITION_LOOP, VELOCITY_LOOP, TORQUE_LOOP)."""
        torque, wanted, error, saturated = cascade_cycle(
            self.coefficients,
            self.loop,
            mode,
            x_ref,
            v_ref,
            a_ref,
            position,
            motor_speed,
            torque_ref,
        )
        return DriveOutput(
            torque=torque, torque_command=wanted, velocity_error=error, saturated=bool(saturated)
        )

    def position_step(
        self,
        position_ref: float,
        velocity_ref: float,
        acceleration_ref: float,
        position: float,
        motor_speed: float,
    ) -> DriveOutput:
        """One cycle of the position loop (cascade_cycle)."""
        return self.cycle(
            POSITION_LOOP, position_ref, velocity_ref, acceleration_ref, position, motor_speed
        )

    def velocity_step(
        self, speed_ref: float, acceleration_ref: float, motor_speed: float
    ) -> DriveOutput:
        """One cycle of the velocity loop at ω* = ``speed_ref`` [rad/s] (cascade_cycle)."""
        return self.cycle(
            VELOCITY_LOOP,
            speed_ref * self.lead_per_rad,
            speed_ref * self.lead_per_rad,
            acceleration_ref,
            0.0,
            motor_speed,
        )

    def torque_step(self, torque_ref: float) -> DriveOutput:
        """Torque mode: the command goes to the current loop within ±T_max; the velocity loop
        follows the motor (its integral preset so a switch back is bumpless)."""
        return self.cycle(TORQUE_LOOP, torque_ref=torque_ref)
