# SPDX-License-Identifier: Apache-2.0
"""Command messages in → checked SI values, or :class:`CommandRejected` naming the field:
cmd_vel (geometry_msgs/TwistStamped or Twist), cmd_force (geometry_msgs/WrenchStamped),
cmd_position (geometry_msgs/PointStamped), joint_commands (sensor_msgs/JointState, as
topic_based_ros2_control sends them) and joint_trajectory (trajectory_msgs/JointTrajectory); each
checked for frame, stamp age, finite values and limits. Pure functions reading the message's
fields only, so rclpy's message objects (the node) and rosbags' dataclasses (replay, numpy
arrays for the float sequences) are checked alike; no ROS import.

Positions are the joint's, as joint_states reports it: the nut's distance from the fixed
bearing [m], the servo's position coordinate.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from ballscrew_ros.axis.trajectory_message import LayoutError, trajectory_arrays
from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.motion.trajectory import TrajectoryPoints, check_points
from ballscrew_ros.servo import ServoLimits


class CommandRejected(BallscrewError, ValueError):
    """A command message that is not applied; the text names the field and the reason."""


def _finite(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise CommandRejected(f"{name} = {value!r} is not finite")
    return value


def _check_header(prefix: str, header: Any, frame: str, now: float, max_age: float) -> None:
    """Frame must be ``frame`` (or empty); a non-zero stamp within max_age of ``now`` (the
    driver's window: ``Received.window``)."""
    if header.frame_id not in ("", frame):
        raise CommandRejected(
            f"{prefix}header.frame_id = {header.frame_id!r}, expected {frame!r} (or empty)"
        )
    t = header.stamp.sec + header.stamp.nanosec * 1e-9
    if max_age > 0.0 and t != 0.0 and abs(t - now) > max_age:
        raise CommandRejected(
            f"{prefix}header.stamp = {t:.6f} s is outside {now - max_age:.6f}"
            f"–{now + max_age:.6f} s (fresh: within command_max_age of the "
            "twin's clock or the node clock)"
        )


def velocity_command(msg: Any, frame: str, now: float, max_age: float, max_speed: float) -> float:
    """The feed velocity [m/s] of a cmd_vel message (twist.linear.z)."""
    if hasattr(msg, "header"):  # TwistStamped (rclpy's or rosbags' class: fields decide)
        _check_header("", msg.header, frame, now, max_age)
        twist, prefix = msg.twist, "twist."
    else:
        twist, prefix = msg, ""
    for part in ("linear", "angular"):
        vec = getattr(twist, part)
        for axis in "xyz":
            _finite(f"{prefix}{part}.{axis}", getattr(vec, axis))
    v = float(twist.linear.z)
    if abs(v) > max_speed:
        raise CommandRejected(
            f"{prefix}linear.z = {v:g} m/s exceeds limits.max_speed = {max_speed:g} m/s"
        )
    return v


def force_command(
    msg: Any, frame: str, now: float, max_age: float, max_force: float
) -> tuple[float, float, float]:
    """The force on the worktable [N] of a cmd_force message (wrench.force; torque unused)."""
    _check_header("", msg.header, frame, now, max_age)
    for part in ("force", "torque"):
        vec = getattr(msg.wrench, part)
        for axis in "xyz":
            _finite(f"wrench.{part}.{axis}", getattr(vec, axis))
    f = msg.wrench.force
    for axis in "xyz":
        value = getattr(f, axis)
        if abs(value) > max_force:
            raise CommandRejected(
                f"wrench.force.{axis} = {value:g} N exceeds limits.max_force = {max_force:g} N"
            )
    return f.x, f.y, f.z


def _in_travel(name: str, position: float, limits: ServoLimits) -> float:
    if not limits.travel_min <= position <= limits.travel_max:
        raise CommandRejected(
            f"{name} = {position:.9g} m is outside the soft travel limits "
            f"[{limits.travel_min:.6f}, {limits.travel_max:.6f}] m"
        )
    return position


def position_command(
    msg: Any, frame: str, now: float, max_age: float, limits: ServoLimits
) -> float:
    """The target joint position [m] of a cmd_position message (point.z)."""
    _check_header("", msg.header, frame, now, max_age)
    for axis in "xyz":
        _finite(f"point.{axis}", getattr(msg.point, axis))
    return _in_travel("point.z", msg.point.z, limits)


@dataclass(frozen=True)
class JointCommand:
    """The joint's entry of a joint_commands message (None = not given)."""

    position: float | None
    velocity: float | None


def _entry(msg_field: Iterable[float], name: str, index: int, n_names: int) -> float | None:
    values = list(msg_field)
    if not values:
        return None
    if len(values) != n_names:
        raise CommandRejected(f"{name} has {len(values)} entries for {n_names} names")
    return _finite(f"{name}[{index}]", float(values[index]))


def torque_command(
    msg: Any, motor_joint: str, now: float, max_age: float, torque_limit: float
) -> float | None:
    """The motor torque [N m] of a joint_commands message whose effort names the motor joint
    (servo mode's torque interface), or None when it gives none; beyond ±torque_limit is
    refused."""
    names = list(msg.name)
    if not motor_joint or motor_joint not in names or not list(msg.effort):
        return None
    _check_header("", msg.header, msg.header.frame_id, now, max_age)
    k = names.index(motor_joint)
    torque = _entry(msg.effort, "effort", k, len(names))
    assert torque is not None
    if abs(torque) > torque_limit:
        raise CommandRejected(
            f"effort[{k}] = {torque:g} N·m exceeds drive.torque_limit = {torque_limit:g} N·m"
        )
    return torque


def joint_command(
    msg: Any, joint: str, now: float, max_age: float, limits: ServoLimits
) -> JointCommand:
    """The position and/or velocity for ``joint`` in a joint_commands message (other joints'
    entries are checked for their count only)."""
    _check_header("", msg.header, msg.header.frame_id, now, max_age)
    names = list(msg.name)
    if joint not in names:
        raise CommandRejected(f"name = {names!r} does not name the joint {joint!r}")
    k = names.index(joint)
    position = _entry(msg.position, "position", k, len(names))
    velocity = _entry(msg.velocity, "velocity", k, len(names))
    if position is None and velocity is None:
        raise CommandRejected(f"neither position nor velocity given for {joint!r}")
    if position is not None:
        _in_travel(f"position[{k}]", position, limits)
    if velocity is not None and abs(velocity) > limits.max_speed:
        raise CommandRejected(
            f"velocity[{k}] = {velocity:g} m/s exceeds limits.max_speed = {limits.max_speed:g} m/s"
        )
    return JointCommand(position, velocity)


def trajectory_command(
    msg: Any, joint: str, now: float, max_age: float, limits: ServoLimits, taken_ns: int
) -> TrajectoryPoints:
    """The points for ``joint`` of a joint_trajectory message, its CDR bytes (what the node
    takes) or a message object, their times [s] from ``taken_ns`` (when the node takes it, on
    the stamps' clock). A stamp later than that is the trajectory's start, as the
    JointTrajectoryController starts one at its header.stamp (axes sent one stamp start
    together): the points come that much later, and the segment to the first point runs from
    the axis' state until then. A zero stamp, or one already past, starts it when taken."""
    try:
        m = trajectory_arrays(msg)
    except LayoutError as exc:
        raise CommandRejected(str(exc)) from None
    _check_header("", m.header, m.header.frame_id, now, max_age)
    # in integer ns: a stamp in float seconds since 1970 is 0.24 µs coarse
    stamp_ns = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
    delay = max(stamp_ns - taken_ns, 0) * 1e-9 if stamp_ns else 0.0
    if joint not in m.joint_names:
        raise CommandRejected(f"joint_names = {m.joint_names!r} does not name the joint {joint!r}")
    if not len(m.time):
        raise CommandRejected("points: the trajectory has no points")
    k = m.joint_names.index(joint)
    positions, velocities, accelerations = (None if v is None else v[:, k] for v in m.values)
    assert positions is not None  # checked: every point has one per joint name
    points = TrajectoryPoints(m.time + delay, positions, velocities, accelerations)
    try:
        check_points(points, limits)
    except ValueError as exc:
        raise CommandRejected(str(exc)) from None
    return points
