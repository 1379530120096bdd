# SPDX-License-Identifier: Apache-2.0
"""The outputs of one output period as CDR bytes, ready for ``Publisher.publish(bytes)``, the bag
and the live view: the same messages as :func:`convert.output_messages`, serialized once.

accel, imu and deflection go out every period (1 kHz): building them as rclpy message objects and
converting those to C cost about a third of the simulation thread's time (py-spy), so they are
packed here with ``struct`` straight from the Samples row (a fixed layout: the header's frame_id
is the only variable part, fixed per node). Alignment padding is zero, as rosbags writes it,
where rclpy leaves it uninitialised: equal values give equal bytes. The rest (pose, joint_states,
contact at pose_rate, /clock) goes through rclpy's serializer.
"""

from __future__ import annotations

import struct
from functools import cache

from rclpy.serialization import serialize_message

from ballscrew_ros.ros import convert
from ballscrew_ros.session import Samples

ENCAPSULATION = b"\x00\x01\x00\x00"   # CDR, little endian
_ACCEL = struct.Struct("<6d")         # geometry_msgs/Accel: linear, angular
_IMU = struct.Struct("<4d9d3d9d3d9d")  # orientation, cov, angular_velocity, cov, linear_acc, cov
_VECTOR3 = struct.Struct("<3d")
_IMU_COV = (-1.0, *(0.0,) * 8)          # covariance[0] = -1: not measured (REP 145)
_ZERO_COV = (0.0,) * 9


@cache
def _header_layout(frame_id: str) -> tuple[struct.Struct, bytes]:
    """The header's struct (sec, nanosec) and the frame_id string with its padding to the next
    8-byte boundary (the first float64 field), as CDR wants it."""
    text = frame_id.encode() + b"\x00"
    end = 8 + 4 + len(text)                    # stamp, string length, characters
    return struct.Struct("<iI"), struct.pack("<I", len(text)) + text + b"\x00" * (-end % 8)


def _header(t_ns: int, frame_id: str) -> bytes:
    stamp, frame = _header_layout(frame_id)
    return ENCAPSULATION + stamp.pack(t_ns // 1_000_000_000, t_ns % 1_000_000_000) + frame


def accel_cdr(s: Samples, i: int, t_ns: int, frames: convert.Frames) -> bytes:
    """geometry_msgs/AccelStamped of :func:`convert.accel_msg`."""
    return _header(t_ns, frames.base) + _ACCEL.pack(*convert.worktable_acceleration(s, i),
                                                    0.0, 0.0, 0.0)


def imu_cdr(s: Samples, i: int, t_ns: int, frames: convert.Frames,
            gravity: tuple[float, float, float]) -> bytes:
    """sensor_msgs/Imu of :func:`convert.imu_msg` (orientation the identity quaternion)."""
    ax, ay, az = convert.worktable_acceleration(s, i)
    return _header(t_ns, frames.imu) + _IMU.pack(
        0.0, 0.0, 0.0, 1.0, *_IMU_COV, 0.0, 0.0, 0.0, *_IMU_COV,
        ax + gravity[0], ay + gravity[1], az + gravity[2], *_ZERO_COV)


def deflection_cdr(s: Samples, i: int, t_ns: int, frames: convert.Frames) -> bytes:
    """geometry_msgs/Vector3Stamped of :func:`convert.deflection_msg`."""
    x, y, z = s.q[i, :3]
    return _header(t_ns, frames.base) + _VECTOR3.pack(float(x), float(y), float(z))


def output_cdr(s: Samples, i: int, t_ns: int, frames: convert.Frames,
               gravity: tuple[float, float, float], with_pose: bool,
               with_clock: bool) -> list[tuple[str, bytes]]:
    """(role, CDR bytes) of one output period, in the order of :func:`convert.output_messages`."""
    out = [("accel", accel_cdr(s, i, t_ns, frames)),
           ("imu", imu_cdr(s, i, t_ns, frames, gravity)),
           ("deflection", deflection_cdr(s, i, t_ns, frames))]
    if with_pose:
        out += [("pose", serialize_message(convert.pose_msg(s, i, t_ns, frames))),
                ("joint_states", serialize_message(convert.joint_state_msg(s, i, t_ns, frames))),
                ("contact", serialize_message(convert.contact_msg(s, i)))]
    if with_clock:
        out.append(("clock", serialize_message(convert.clock_msg(t_ns))))
    return out
