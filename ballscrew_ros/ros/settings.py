# SPDX-License-Identifier: Apache-2.0
"""The feed_axis node's settings as plain data: the read-only structure fixed at start and the
run-time settings, with the validation of a proposed set (``ValueError`` naming the parameter).
No ROS: the node and replay build these from parameter values by name."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from ballscrew_ros.servo import DEFAULT_PROFILE, ProfileLimits, ServoLimits


@dataclass(frozen=True)
class Structure:
    """Read-only settings fixed at start (rates in Hz, frames, session options)."""

    publish_rate: int          # imu, accel (and the model's output period = 1/publish_rate)
    pose_rate: int             # pose, joint_states, contact; divides publish_rate
    publish_clock: bool
    cmd_vel_stamped: bool
    start_position: float      # ξ at the start
    fixed_position: bool
    backend: str
    frame_id: str              # the axis base frame (pose, accel, commands)
    imu_frame_id: str
    joint_name: str
    diagnostics_period: float  # s, wall clock

    @property
    def output_period(self) -> float:
        return 1.0 / self.publish_rate

    @property
    def pose_every(self) -> int:
        """Output periods per pose/joint_states/contact message."""
        return self.publish_rate // self.pose_rate


@dataclass(frozen=True)
class Settings:
    """Run-time settings (SI): pacing, servo limits, command checks, excitation, IMU gravity."""

    speed_factor: float                       # 1 = real time, > 1 faster, 0 = as fast as possible
    max_speed: float                          # m/s
    max_acceleration: float                   # m/s²
    command_timeout: float                    # s of model time, 0 = off
    max_force: float                          # N, per component of cmd_force and the excitation
    command_max_age: float                    # s, |stamp − now| allowed, 0 = off
    max_lag: float                            # s of wall time the pacing may fall behind
    amplitude: tuple[float, float, float]     # N, harmonic excitation A (x, y, z)
    frequency: float                          # Hz, excitation f (ω = 2πf)
    gravity: tuple[float, float, float]       # m/s², added to the IMU's linear_acceleration
    profile: ProfileLimits = DEFAULT_PROFILE  # servo.max_velocity/_acceleration/_jerk

    @property
    def omega(self) -> float:
        return 2.0 * math.pi * self.frequency

    def limits(self, travel: ServoLimits) -> ServoLimits:
        """The servo limits: these settings plus the soft travel limits of ``travel``; the
        planned-motion limits (servo.*) capped at limits.max_speed / limits.max_acceleration."""
        p = self.profile   # planned motion within the axis' envelope (limits.*)
        return ServoLimits(max_speed=self.max_speed, max_acceleration=self.max_acceleration,
                           travel_min=travel.travel_min, travel_max=travel.travel_max,
                           command_timeout=self.command_timeout, profile=ProfileLimits(
                               velocity=min(p.velocity, self.max_speed),
                               acceleration=min(p.acceleration, self.max_acceleration),
                               jerk=p.jerk))


#: parameters that may change while the node runs (the rest are read-only)
RUNTIME = ("speed_factor", "limits.max_speed", "limits.max_acceleration", "limits.max_force",
           "command_timeout", "command_max_age", "max_lag", "excitation.amplitude",
           "excitation.frequency", "imu.gravity", "servo.max_velocity", "servo.max_acceleration",
           "servo.max_jerk")


def _vector3(name: str, value: Any) -> tuple[float, float, float]:
    try:
        vec = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected 3 numbers, got {value!r}") from None
    if len(vec) != 3:
        raise ValueError(f"{name}: expected 3 numbers (x, y, z), got {len(vec)}")
    for axis, x in zip("xyz", vec):
        if not math.isfinite(x):
            raise ValueError(f"{name}[{axis}] = {x!r} is not finite")
    return vec  # type: ignore[return-value]


def runtime_settings(values: dict[str, Any]) -> Settings:
    """Settings from parameter values (name → Python value); ValueError names what is wrong."""
    s = Settings(
        speed_factor=float(values["speed_factor"]),
        max_speed=float(values["limits.max_speed"]),
        max_acceleration=float(values["limits.max_acceleration"]),
        command_timeout=float(values["command_timeout"]),
        max_force=float(values["limits.max_force"]),
        command_max_age=float(values["command_max_age"]),
        max_lag=float(values["max_lag"]),
        amplitude=_vector3("excitation.amplitude", values["excitation.amplitude"]),
        frequency=float(values["excitation.frequency"]),
        gravity=_vector3("imu.gravity", values["imu.gravity"]),
        profile=ProfileLimits(velocity=float(values["servo.max_velocity"]),
                              acceleration=float(values["servo.max_acceleration"]),
                              jerk=float(values["servo.max_jerk"])))
    for name in ("speed_factor", "limits.max_speed", "limits.max_acceleration", "command_timeout",
                 "limits.max_force", "command_max_age", "max_lag", "excitation.frequency",
                 "servo.max_velocity", "servo.max_acceleration", "servo.max_jerk"):
        if not math.isfinite(float(values[name])):
            raise ValueError(f"{name} = {values[name]!r} is not finite")
    for axis, a in zip("xyz", s.amplitude):
        if abs(a) > s.max_force:
            raise ValueError(f"excitation.amplitude[{axis}] = {a:g} N exceeds limits.max_force "
                             f"= {s.max_force:g} N")
    return s


def structure(values: dict[str, Any]) -> Structure:
    """The read-only settings; ValueError names what is wrong."""
    st = Structure(**{f.name: values[f.name] for f in fields(Structure)})
    if st.publish_rate % st.pose_rate:
        raise ValueError(f"pose_rate = {st.pose_rate} Hz must divide publish_rate = "
                         f"{st.publish_rate} Hz")
    if st.backend not in ("auto", "fast", "reference"):
        raise ValueError(f"backend = {st.backend!r} is not one of auto, fast, reference")
    return st




def settings_values(s: Settings) -> dict[str, Any]:
    """The run-time parameter values (by name) that :func:`runtime_settings` turns into ``s``."""
    return {"speed_factor": s.speed_factor, "limits.max_speed": s.max_speed,
            "limits.max_acceleration": s.max_acceleration, "limits.max_force": s.max_force,
            "command_timeout": s.command_timeout, "command_max_age": s.command_max_age,
            "max_lag": s.max_lag, "excitation.amplitude": list(s.amplitude),
            "excitation.frequency": s.frequency, "imu.gravity": list(s.gravity),
            "servo.max_velocity": s.profile.velocity,
            "servo.max_acceleration": s.profile.acceleration, "servo.max_jerk": s.profile.jerk}
