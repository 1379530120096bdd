# SPDX-License-Identifier: Apache-2.0
"""Message conversion for the feed_axis node: a row of :class:`Samples` → the sensor messages
(the commands in are checked by ballscrew_ros/axis/commands.py, on any object with the message's
fields). Pure functions building message objects; no node, no publishing.

The values are axis/outputs.py's (the CDR packer's too); the axis frame (MODEL.md): z along the
screw, origin at the fixed-bearing end. Everything in SI.
"""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, PoseStamped, Vector3Stamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from ballscrew_ros.axis.outputs import (
    CONTACT_DIMS,
    SERVO_STATE_DIMS,
    Frames,
    contact_values,
    following_error_value,
    joint_values,
    motor_joint_values,
    servo_state_values,
    worktable_acceleration,
    worktable_position,
)
from ballscrew_ros.session import Samples


def stamp(t_ns: int) -> Time:
    """A builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def pose_msg(s: Samples, i: int, t_ns: int, frames: Frames) -> PoseStamped:
    m = PoseStamped()
    m.header.stamp = stamp(t_ns)
    m.header.frame_id = frames.base
    m.pose.position.x, m.pose.position.y, m.pose.position.z = worktable_position(s, i)
    m.pose.orientation.w = 1.0
    return m


def deflection_msg(s: Samples, i: int, t_ns: int, frames: Frames) -> Vector3Stamped:
    """The worktable's dynamic displacement from its nominal feed motion (x_w, y_w, z_w) [m]."""
    m = Vector3Stamped()
    m.header.stamp = stamp(t_ns)
    m.header.frame_id = frames.base
    m.vector.x, m.vector.y, m.vector.z = (float(x) for x in s.q[i, :3])
    return m


def accel_msg(s: Samples, i: int, t_ns: int, frames: Frames) -> AccelStamped:
    m = AccelStamped()
    m.header.stamp = stamp(t_ns)
    m.header.frame_id = frames.base
    m.accel.linear.x, m.accel.linear.y, m.accel.linear.z = worktable_acceleration(s, i)
    return m


def imu_msg(
    s: Samples, i: int, t_ns: int, frames: Frames, gravity: tuple[float, float, float]
) -> Imu:
    """A piezoelectric accelerometer: acceleration only (plus ``gravity`` if set); orientation
    and angular velocity unknown (covariance[0] = −1, REP 145)."""
    m = Imu()
    m.header.stamp = stamp(t_ns)
    m.header.frame_id = frames.imu
    ax, ay, az = worktable_acceleration(s, i)
    m.linear_acceleration.x = ax + gravity[0]
    m.linear_acceleration.y = ay + gravity[1]
    m.linear_acceleration.z = az + gravity[2]
    m.orientation_covariance[0] = -1.0
    m.angular_velocity_covariance[0] = -1.0
    return m


def joint_state_msg(s: Samples, i: int, t_ns: int, frames: Frames) -> JointState:
    """The prismatic joint of :func:`joint_values`, and in servo mode the motor joint of
    :func:`motor_joint_values`."""
    m = JointState()
    m.header.stamp = stamp(t_ns)
    joints = [joint_values(s, i)]
    m.name = [frames.joint]
    if frames.motor_joint:
        joints.append(motor_joint_values(s, i))
        m.name.append(frames.motor_joint)
    m.position, m.velocity, m.effort = ([j[k] for j in joints] for k in range(3))
    return m


def labelled_array(dims: list[tuple[str, int, int]], data: list[float]) -> Float64MultiArray:
    m = Float64MultiArray()
    m.layout.dim = [
        MultiArrayDimension(label=label, size=size, stride=stride) for label, size, stride in dims
    ]
    m.data = data
    return m


def contact_msg(s: Samples, i: int) -> Float64MultiArray:
    """:func:`contact_values` with the rows × columns labelled in the layout."""
    return labelled_array(CONTACT_DIMS, contact_values(s, i))


def servo_state_msg(s: Samples, i: int, frames: Frames) -> Float64MultiArray:
    """servo/state: :func:`servo_state_values`, labelled in the layout."""
    return labelled_array(SERVO_STATE_DIMS, servo_state_values(s, i, frames.torque_constant))


def following_error_msg(s: Samples, i: int) -> Float64:
    return Float64(data=following_error_value(s, i))


def clock_msg(t_ns: int) -> Clock:
    return Clock(clock=stamp(t_ns))


def diagnostics_msg(
    t_ns: int, name: str, level: int, message: str, values: dict[str, str], hardware_id: str
) -> DiagnosticArray:
    """One DiagnosticStatus (``level`` as DiagnosticStatus.OK/WARN/ERROR) with key/values;
    ``hardware_id`` tells the axes of a machine apart (the aggregator, Foxglove's panel)."""
    m = DiagnosticArray()
    m.header.stamp = stamp(t_ns)
    m.status = [
        DiagnosticStatus(
            level=bytes([level]),
            name=name,
            message=message,
            hardware_id=hardware_id,
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        )
    ]
    return m


def output_messages(
    s: Samples,
    i: int,
    t_ns: int,
    frames: Frames,
    gravity: tuple[float, float, float],
    with_pose: bool,
    with_clock: bool,
) -> list[tuple[str, Any]]:
    """(role, message) of one output period, in publishing order: accel, imu, deflection every
    period; pose, joint_states, contact, following_error (and servo_state in servo mode: a
    motor joint in ``frames``) when ``with_pose``; clock when ``with_clock``."""
    out: list[tuple[str, Any]] = [
        ("accel", accel_msg(s, i, t_ns, frames)),
        ("imu", imu_msg(s, i, t_ns, frames, gravity)),
        ("deflection", deflection_msg(s, i, t_ns, frames)),
    ]
    if with_pose:
        out += [
            ("pose", pose_msg(s, i, t_ns, frames)),
            ("joint_states", joint_state_msg(s, i, t_ns, frames)),
            ("contact", contact_msg(s, i)),
            ("following_error", following_error_msg(s, i)),
        ]
        if frames.motor_joint:
            out.append(("servo_state", servo_state_msg(s, i, frames)))
    if with_clock:
        out.append(("clock", clock_msg(t_ns)))
    return out
