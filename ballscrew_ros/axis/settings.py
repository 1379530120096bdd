# SPDX-License-Identifier: Apache-2.0
"""The feed_axis node's settings as plain data: the read-only structure fixed at start and the
run-time settings, with the validation of a proposed set (``ValueError`` naming the parameter,
the value and the range: the schema's checker on node_settings' descriptions). No ROS: the node
and replay build these from parameter values by name."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from ballscrew_ros.node_settings import (
    RUNTIME,
    NodeValues,
    check_parameter,
    offline_defaults,
    read_node_file,
)
from ballscrew_ros.params import ParameterError
from ballscrew_ros.servo import ProfileLimits, ServoLimits


@dataclass(frozen=True)
class Structure:
    """Read-only settings fixed at start (rates in Hz, frames, session options)."""

    publish_rate: int  # imu, accel (and the model's output period = 1/publish_rate)
    pose_rate: int  # pose, joint_states, contact; divides publish_rate
    publish_clock: bool
    cmd_vel_stamped: bool
    start_position: float  # ξ at the start
    fixed_position: bool
    backend: str
    frame_id: str  # the axis base frame (pose, accel, commands)
    imu_frame_id: str
    joint_name: str
    motor_joint_name: str  # the motor's revolute joint (joint_states in servo mode)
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

    speed_factor: float  # 1 = real time, > 1 faster, 0 = as fast as possible
    max_speed: float  # m/s
    max_acceleration: float  # m/s²
    command_timeout: float  # s of model time, 0 = off
    max_force: float  # N, per component of cmd_force and the excitation
    command_max_age: float  # s, |stamp − now| allowed, 0 = off
    max_lag: float  # s of wall time the pacing may fall behind
    amplitude: tuple[float, float, float]  # N, harmonic excitation A (x, y, z)
    frequency: float  # Hz, excitation f (the driver's Load.from_hz)
    gravity: tuple[float, float, float]  # m/s², added to the IMU's linear_acceleration
    profile: ProfileLimits  # servo.max_velocity/_acceleration/_jerk

    def limits(self, travel: ServoLimits) -> ServoLimits:
        """The servo limits: these settings plus the soft travel limits of ``travel``; the
        planned-motion limits (servo.*) capped at limits.max_speed / limits.max_acceleration."""
        return ServoLimits(
            max_speed=self.max_speed,
            max_acceleration=self.max_acceleration,
            travel_min=travel.travel_min,
            travel_max=travel.travel_max,
            command_timeout=self.command_timeout,
            profile=self.profile.within(self.max_speed, self.max_acceleration),
        )


def runtime_settings(values: dict[str, Any]) -> Settings:
    """Settings from parameter values (name → Python value); ValueError names what is wrong."""
    v = {name: check_parameter(name, values[name]) for name in RUNTIME}
    s = Settings(
        speed_factor=v["speed_factor"],
        max_speed=v["limits.max_speed"],
        max_acceleration=v["limits.max_acceleration"],
        command_timeout=v["command_timeout"],
        max_force=v["limits.max_force"],
        command_max_age=v["command_max_age"],
        max_lag=v["max_lag"],
        amplitude=v["excitation.amplitude"],
        frequency=v["excitation.frequency"],
        gravity=v["imu.gravity"],
        profile=ProfileLimits(
            velocity=v["servo.max_velocity"],
            acceleration=v["servo.max_acceleration"],
            jerk=v["servo.max_jerk"],
        ),
    )
    for axis, a in zip("xyz", s.amplitude):
        if abs(a) > s.max_force:
            raise ParameterError(
                f"excitation.amplitude[{axis}] = {a:g} N exceeds "
                f"limits.max_force = {s.max_force:g} N"
            )
    return s


def structure(values: dict[str, Any]) -> Structure:
    """The read-only settings; ParameterError names what is wrong."""
    st = Structure(**{f.name: check_parameter(f.name, values[f.name]) for f in fields(Structure)})
    if st.publish_rate % st.pose_rate:
        raise ParameterError(
            f"pose_rate = {st.pose_rate} Hz must divide publish_rate = {st.publish_rate} Hz"
        )
    return st


def settings_values(s: Settings) -> dict[str, Any]:
    """The run-time parameter values (by name) that :func:`runtime_settings` turns into ``s``."""
    return {
        "speed_factor": s.speed_factor,
        "limits.max_speed": s.max_speed,
        "limits.max_acceleration": s.max_acceleration,
        "limits.max_force": s.max_force,
        "command_timeout": s.command_timeout,
        "command_max_age": s.command_max_age,
        "max_lag": s.max_lag,
        "excitation.amplitude": list(s.amplitude),
        "excitation.frequency": s.frequency,
        "imu.gravity": list(s.gravity),
        "servo.max_velocity": s.profile.velocity,
        "servo.max_acceleration": s.profile.acceleration,
        "servo.max_jerk": s.profile.jerk,
    }


def node_values(path: str | None) -> NodeValues:
    """The node parameters of an offline run: the file ``path``'s, with the node's checks of
    the whole set (pose_rate divides publish_rate, the excitation within limits.max_force), or
    without a file the offline defaults. ParameterError names the file and the parameter."""
    if path is None:
        return offline_defaults()
    node = read_node_file(path)
    try:
        structure(dict(node.values))
        runtime_settings(dict(node.values))
    except ValueError as exc:
        raise ParameterError(f"{path}: {exc}") from None
    return node
