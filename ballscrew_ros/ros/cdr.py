# SPDX-License-Identifier: Apache-2.0
"""The outputs of one output period as CDR bytes, ready for ``Publisher.publish(bytes)``, the bag
and the live view: the same messages as :func:`convert.output_messages`, serialized once.

Building rclpy message objects and converting those to C cost about a third of the simulation
thread's time (py-spy; a PoseStamped alone ~95 µs on this machine, its serialization ~70 µs), so
every output is packed here with ``struct`` straight from the Samples row. Each layout is fixed
per node (the frame ids and the joint name are its only variable parts): the constant bytes are
built once (:class:`_Cdr`), the values packed into them. Alignment padding is zero, as rosbags
writes it, where rclpy leaves it uninitialised: equal values give equal bytes, canonical (replay
writes these bytes too, so two replays of a bag are equal byte for byte).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Collection
from functools import cache

from ballscrew_ros.axis import outputs
from ballscrew_ros.session import Samples

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian
_ACCEL = struct.Struct("<6d")  # geometry_msgs/Accel: linear, angular
_IMU = struct.Struct("<4d9d3d9d3d9d")  # orientation, cov, angular_velocity, cov, linear_acc, cov
_VECTOR3 = struct.Struct("<3d")
_POSE = struct.Struct("<7d")  # geometry_msgs/Pose: position, orientation (x, y, z, w)
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time
_FLOAT64 = struct.Struct("<d")
_CONTACT = struct.Struct(f"<{len(outputs.CONTACT_ROWS) * len(outputs.CONTACT_COLUMNS)}d")
_SERVO_STATE = struct.Struct(f"<{len(outputs.SERVO_STATE)}d")
#: JointState's three one-element sequences after the first count: value, (count, pad), ...
_JOINT_VALUES = struct.Struct("<dI4xdI4xd")
#: the same with two joints (the prismatic and the motor joint)
_TWO_JOINT_VALUES = struct.Struct("<2dI4x2dI4x2d")
_IMU_COV = (-1.0, *(0.0,) * 8)  # covariance[0] = -1: not measured (REP 145)
_ZERO_COV = (0.0,) * 9


class _Cdr:
    """Builds the constant part of a layout: CDR (XCDR1, little endian), each primitive aligned
    to its size counted from the end of the encapsulation header."""

    def __init__(self) -> None:
        self.data = bytearray()

    def align(self, size: int) -> _Cdr:
        self.data += b"\x00" * (-len(self.data) % size)
        return self

    def uint32(self, value: int) -> _Cdr:
        self.align(4).data += struct.pack("<I", value)
        return self

    def string(self, text: str) -> _Cdr:
        raw = text.encode() + b"\x00"
        self.uint32(len(raw)).data += raw
        return self


@cache
def _after_stamp(frame_id: str) -> bytes:
    """A std_msgs/Header's frame_id after its stamp, padded to the next 8-byte boundary (the
    first float64 field of every stamped output with one)."""
    return bytes(_Cdr().uint32(0).uint32(0).string(frame_id).align(8).data[8:])


@cache
def _joint_state_layout(*joints: str) -> bytes:
    """sensor_msgs/JointState after its stamp, up to its first value: the frame_id (empty, as
    joint states have it), name = joints, the position count and the padding before it."""
    c = _Cdr().uint32(0).uint32(0).string("").uint32(len(joints))
    for joint in joints:
        c.string(joint)
    return bytes(c.uint32(len(joints)).align(8).data[8:])


def _array_layout(dims: list[tuple[str, int, int]]) -> bytes:
    """std_msgs/Float64MultiArray up to its data: the layout ``dims`` (label, size, stride) of
    convert.labelled_array, data_offset 0 and the data count."""
    c = _Cdr().uint32(len(dims))
    for label, size, stride in dims:
        c.string(label).uint32(size).uint32(stride)
    return ENCAPSULATION + bytes(c.uint32(0).uint32(dims[0][2]).align(8).data)


_CONTACT_LAYOUT = _array_layout(outputs.CONTACT_DIMS)
_SERVO_STATE_LAYOUT = _array_layout(outputs.SERVO_STATE_DIMS)


def _stamp(t_ns: int) -> bytes:
    return _STAMP.pack(t_ns // 1_000_000_000, t_ns % 1_000_000_000)


def _header(t_ns: int, frame_id: str) -> bytes:
    return ENCAPSULATION + _stamp(t_ns) + _after_stamp(frame_id)


def accel_cdr(s: Samples, i: int, t_ns: int, frames: outputs.Frames) -> bytes:
    """geometry_msgs/AccelStamped of :func:`convert.accel_msg`."""
    return _header(t_ns, frames.base) + _ACCEL.pack(
        *outputs.worktable_acceleration(s, i), 0.0, 0.0, 0.0
    )


def imu_cdr(
    s: Samples, i: int, t_ns: int, frames: outputs.Frames, gravity: tuple[float, float, float]
) -> bytes:
    """sensor_msgs/Imu of :func:`convert.imu_msg` (orientation the identity quaternion)."""
    ax, ay, az = outputs.worktable_acceleration(s, i)
    return _header(t_ns, frames.imu) + _IMU.pack(
        0.0,
        0.0,
        0.0,
        1.0,
        *_IMU_COV,
        0.0,
        0.0,
        0.0,
        *_IMU_COV,
        ax + gravity[0],
        ay + gravity[1],
        az + gravity[2],
        *_ZERO_COV,
    )


def deflection_cdr(s: Samples, i: int, t_ns: int, frames: outputs.Frames) -> bytes:
    """geometry_msgs/Vector3Stamped of :func:`convert.deflection_msg`."""
    x, y, z = s.q[i, :3]
    return _header(t_ns, frames.base) + _VECTOR3.pack(float(x), float(y), float(z))


def pose_cdr(s: Samples, i: int, t_ns: int, frames: outputs.Frames) -> bytes:
    """geometry_msgs/PoseStamped of :func:`convert.pose_msg`."""
    return _header(t_ns, frames.base) + _POSE.pack(
        *outputs.worktable_position(s, i), 0.0, 0.0, 0.0, 1.0
    )


def joint_state_cdr(s: Samples, i: int, t_ns: int, frames: outputs.Frames) -> bytes:
    """sensor_msgs/JointState of :func:`convert.joint_state_msg`."""
    position, velocity, effort = outputs.joint_values(s, i)
    if frames.motor_joint:
        angle, speed, torque = outputs.motor_joint_values(s, i)
        return (
            ENCAPSULATION
            + _stamp(t_ns)
            + _joint_state_layout(frames.joint, frames.motor_joint)
            + _TWO_JOINT_VALUES.pack(position, angle, 2, velocity, speed, 2, effort, torque)
        )
    return (
        ENCAPSULATION
        + _stamp(t_ns)
        + _joint_state_layout(frames.joint)
        + _JOINT_VALUES.pack(position, 1, velocity, 1, effort)
    )


def contact_cdr(s: Samples, i: int) -> bytes:
    """std_msgs/Float64MultiArray of :func:`convert.contact_msg`."""
    return _CONTACT_LAYOUT + _CONTACT.pack(*outputs.contact_values(s, i))


def servo_state_cdr(s: Samples, i: int, frames: outputs.Frames) -> bytes:
    """std_msgs/Float64MultiArray of :func:`convert.servo_state_msg`."""
    return _SERVO_STATE_LAYOUT + _SERVO_STATE.pack(
        *outputs.servo_state_values(s, i, frames.torque_constant)
    )


def following_error_cdr(s: Samples, i: int) -> bytes:
    """std_msgs/Float64 of :func:`convert.following_error_msg`."""
    return ENCAPSULATION + _FLOAT64.pack(outputs.following_error_value(s, i))


def clock_cdr(t_ns: int) -> bytes:
    """rosgraph_msgs/Clock of :func:`convert.clock_msg`."""
    return ENCAPSULATION + _stamp(t_ns)


def output_cdr(
    s: Samples,
    i: int,
    t_ns: int,
    frames: outputs.Frames,
    gravity: tuple[float, float, float],
    with_pose: bool,
    with_clock: bool,
    skip: Collection[str] = (),
) -> list[tuple[str, bytes]]:
    """(role, CDR bytes) of one output period, in the order of :func:`convert.output_messages`;
    the roles in ``skip`` are not packed (the node's outputs that nobody takes this period)."""
    packers: list[tuple[str, Callable[[], bytes]]] = [
        ("accel", lambda: accel_cdr(s, i, t_ns, frames)),
        ("imu", lambda: imu_cdr(s, i, t_ns, frames, gravity)),
        ("deflection", lambda: deflection_cdr(s, i, t_ns, frames)),
    ]
    if with_pose:
        packers += [
            ("pose", lambda: pose_cdr(s, i, t_ns, frames)),
            ("joint_states", lambda: joint_state_cdr(s, i, t_ns, frames)),
            ("contact", lambda: contact_cdr(s, i)),
            ("following_error", lambda: following_error_cdr(s, i)),
        ]
        if frames.motor_joint:
            packers.append(("servo_state", lambda: servo_state_cdr(s, i, frames)))
    if with_clock:
        packers.append(("clock", lambda: clock_cdr(t_ns)))
    return [(role, pack()) for role, pack in packers if role not in skip]
