# SPDX-License-Identifier: Apache-2.0
"""Motion command messages in: cmd_position (geometry_msgs/PointStamped),
joint_commands (sensor_msgs/JointState, as topic_based_ros2_control sends them) and
joint_trajectory (trajectory_msgs/JointTrajectory) → checked SI values, or
:class:`~ballscrew_ros.ros.convert.CommandRejected` naming the field; checked as convert.py
checks cmd_vel (frame, stamp age, finite values, limits). Pure functions on message objects.

Positions are the joint's, as joint_states reports it: the nut's distance from the fixed
bearing [m], the servo's position coordinate.
"""

from __future__ import annotations

from dataclasses import dataclass

from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ballscrew_ros.motion.trajectory import TrajectoryPoint, check_points
from ballscrew_ros.ros.convert import CommandRejected, _check_header, _finite
from ballscrew_ros.servo import ServoLimits


def _in_travel(name: str, position: float, limits: ServoLimits) -> float:
    if not limits.travel_min <= position <= limits.travel_max:
        raise CommandRejected(f"{name} = {position:.9g} m is outside the soft travel limits "
                              f"[{limits.travel_min:.6f}, {limits.travel_max:.6f}] m")
    return position


def position_command(msg: PointStamped, frame: str, now: float, max_age: float,
                     limits: ServoLimits) -> float:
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


def _entry(msg_field, name: str, index: int, n_names: int) -> float | None:
    values = list(msg_field)
    if not values:
        return None
    if len(values) != n_names:
        raise CommandRejected(f"{name} has {len(values)} entries for {n_names} names")
    return _finite(f"{name}[{index}]", float(values[index]))


def torque_command(msg: JointState, motor_joint: str, now: float, max_age: float,
                   torque_limit: float) -> float | None:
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
        raise CommandRejected(f"effort[{k}] = {torque:g} N·m exceeds drive.torque_limit = "
                              f"{torque_limit:g} N·m")
    return torque


def joint_command(msg: JointState, joint: str, now: float, max_age: float,
                  limits: ServoLimits) -> JointCommand:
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
        raise CommandRejected(f"velocity[{k}] = {velocity:g} m/s exceeds limits.max_speed = "
                              f"{limits.max_speed:g} m/s")
    return JointCommand(position, velocity)


def trajectory_command(msg: JointTrajectory, joint: str, now: float, max_age: float,
                       limits: ServoLimits) -> tuple[TrajectoryPoint, ...]:
    """The points for ``joint`` of a joint_trajectory message (time_from_start [s] from when
    the node takes it: a zero stamp means now; a non-zero one is only checked for its age)."""
    _check_header("", msg.header, msg.header.frame_id, now, max_age)
    names = list(msg.joint_names)
    if joint not in names:
        raise CommandRejected(f"joint_names = {names!r} does not name the joint {joint!r}")
    k, n = names.index(joint), len(names)
    points = []
    for i, p in enumerate(msg.points):
        pre = f"points[{i}]."
        position = _entry(p.positions, pre + "positions", k, n)
        if position is None:
            raise CommandRejected(f"{pre}positions is empty")
        t = p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
        points.append(TrajectoryPoint(t, position, _entry(p.velocities, pre + "velocities", k, n),
                                      _entry(p.accelerations, pre + "accelerations", k, n)))
    try:
        check_points(tuple(points), limits)
    except ValueError as exc:
        raise CommandRejected(str(exc)) from None
    return tuple(points)

