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
            raise ParameterError(f"servo.velocity_integral_time = "
                                 f"{self.velocity_integral_time!r} must be ≥ 0 "
                                 "(0 = no integral action)")
        for name in ("velocity_feedforward", "acceleration_feedforward"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 1.0):
                raise ParameterError(f"servo.{name} = {value!r} must be in [0, 1]")
        if self.feedback not in FEEDBACKS:
            raise ParameterError(f"servo.feedback = {self.feedback!r} is not one of "
                                 f"{', '.join(FEEDBACKS)}")


@dataclass(frozen=True)
class DriveOutput:
    """One cycle's result: the motor torque held over the next cycle [N m] (the current loop's
    output), the torque the loops asked for before the limit, the velocity error [rad/s] and
    whether the torque limit cut the command."""

    torque: float
    torque_command: float
    velocity_error: float
    saturated: bool


class CascadeServo:
    """Position → velocity → torque cascade of one drive.

    Units at the loops: positions and velocities of the worktable in m and m/s (the position
    loop), the motor in rad/s and N m (the velocity and torque loops); ``lead_per_rad`` = P_h/2π
    converts. ``total_inertia`` (J_total reflected to the motor) scales the acceleration
    feedforward, T_ff = k_a J_total a_ref / p.
    """

    def __init__(self, settings: CascadeSettings, lead_per_rad: float, total_inertia: float,
                 torque_limit: float) -> None:
        settings.check()
        self.settings = settings
        self.lead_per_rad = lead_per_rad
        self.total_inertia = total_inertia
        self.torque_limit = torque_limit
        # exact discretisation of the first-order current loop: T += (1 − e^{−ω_c T_s})(T* − T)
        self._lag = 1.0 - math.exp(-2.0 * math.pi * settings.current_loop_bandwidth
                                   * settings.cycle)
        self.integral = 0.0      # ∫ e_ω dt [rad]
        self.torque = 0.0        # the current loop's output [N m]

    def preset(self, torque: float) -> None:
        """Start bumpless at ``torque`` (a holding torque at standstill): the integral gives it
        at zero velocity error, and the current loop holds it."""
        s = self.settings
        self.torque = torque
        self.integral = (torque * s.velocity_integral_time / s.velocity_gain
                         if s.velocity_integral_time > 0.0 else 0.0)

    def position_step(self, position_ref: float, velocity_ref: float, acceleration_ref: float,
                      position: float, motor_speed: float) -> DriveOutput:
        """One cycle of the position loop: v* = K_v (x_ref − x) + k_v v_ref [m/s], then the
        velocity loop at ω* = v*/p with the acceleration feedforward."""
        s = self.settings
        v_cmd = s.kv * (position_ref - position) + s.velocity_feedforward * velocity_ref
        return self.velocity_step(v_cmd / self.lead_per_rad, acceleration_ref, motor_speed)

    def velocity_step(self, speed_ref: float, acceleration_ref: float,
                      motor_speed: float) -> DriveOutput:
        """One cycle of the velocity loop: T* = K_p (e + ∫e dt / T_i) + k_a J_total a_ref / p,
        e = ω* − ω, limited to ±T_max; the integral holds while the limit cuts in the direction
        of e (anti-windup); then the current loop."""
        s = self.settings
        error = speed_ref - motor_speed
        integral = self.integral + error * s.cycle
        feedforward = (s.acceleration_feedforward * self.total_inertia * acceleration_ref
                       / self.lead_per_rad)
        ti = s.velocity_integral_time
        wanted = s.velocity_gain * (error + (integral / ti if ti > 0.0 else 0.0)) + feedforward
        limited = max(-self.torque_limit, min(self.torque_limit, wanted))
        saturated = limited != wanted
        if not saturated or (wanted > 0.0) != (error > 0.0):
            self.integral = integral if ti > 0.0 else 0.0
        return self._current_loop(limited, wanted, error, saturated)

    def torque_step(self, torque_ref: float) -> DriveOutput:
        """Torque mode: the command goes to the current loop within ±T_max; the velocity loop
        follows the motor (its integral preset so a switch back is bumpless)."""
        limited = max(-self.torque_limit, min(self.torque_limit, torque_ref))
        out = self._current_loop(limited, torque_ref, 0.0, limited != torque_ref)
        self.preset(self.torque)
        return out

    def _current_loop(self, command: float, wanted: float, error: float,
                      saturated: bool) -> DriveOutput:
        self.torque += self._lag * (command - self.torque)
        return DriveOutput(torque=self.torque, torque_command=wanted, velocity_error=error,
                           saturated=saturated)
