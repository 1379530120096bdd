# SPDX-License-Identifier: Apache-2.0
"""The axis outputs of one :class:`Samples` row as plain SI values, in the axis frame (MODEL.md: z
along the screw, origin at the fixed-bearing end): the one definition that the node's message
builders (ros/convert.py) and the CDR packer (ros/cdr.py, which the node and replay publish and
record) both read, with the frames and the array labels of the outputs. No ROS import."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ballscrew_ros.axis.settings import Structure
from ballscrew_ros.model.drive import motor_current
from ballscrew_ros.params import ModelParams
from ballscrew_ros.session import Samples

#: rows and columns of the worktable/contact array (row-major, data[row * 2 + column])
CONTACT_ROWS = ("loaded_balls", "axial_load_N", "mean_contact_angle_rad")
CONTACT_COLUMNS = ("left", "right")
#: the servo/state array (servo mode): the drive's own quantities, SI, units in the labels; the
#: same names are the /diagnostics keys
SERVO_STATE = (
    "motor_torque_Nm",
    "motor_current_A",
    "velocity_error_rad_s",
    "torque_saturated",
    "following_error_m",
)


@dataclass(frozen=True)
class Frames:
    base: str  # the axis base frame (pose, accel, commands)
    imu: str  # the accelerometer on the nut end face
    joint: str  # the prismatic joint's name
    motor_joint: str = ""  # the motor's revolute joint (drive.model = servo), "" = none
    #: K_t [N m/A] of the motor current in servo/state (drive.torque_constant; servo mode)
    torque_constant: float = 1.0


def output_frames(st: Structure, params: ModelParams, servo: bool) -> Frames:
    """The Frames of a node's (or a replay's) Structure ``st`` and ModelParams ``params``;
    ``servo``: drive.model = servo (the motor joint and servo/state are published)."""
    return Frames(
        base=st.frame_id,
        imu=st.imu_frame_id,
        joint=st.joint_name,
        motor_joint=st.motor_joint_name if servo else "",
        torque_constant=params.drive.torque_constant,
    )


def worktable_position(s: Samples, i: int) -> tuple[float, float, float]:
    """Nominal travel plus the dynamic displacement (x_w, y_w, nut position + z_w) [m]."""
    return float(s.q[i, 0]), float(s.q[i, 1]), float(s.nut_position[i] + s.q[i, 2])


def worktable_acceleration(s: Samples, i: int) -> tuple[float, float, float]:
    """Feed acceleration plus the dynamic acceleration [m/s²]."""
    return float(s.a[i, 0]), float(s.a[i, 1]), float(s.feed_acceleration[i] + s.a[i, 2])


def joint_values(s: Samples, i: int) -> tuple[float, float, float]:
    """The prismatic joint: position [m], velocity [m/s], effort = axial contact force [N]."""
    return (
        worktable_position(s, i)[2],
        float(s.feed_velocity[i] + s.v[i, 2]),
        float(s.contact_force[i, 2]),
    )


def motor_joint_values(s: Samples, i: int) -> tuple[float, float, float]:
    """The motor's revolute joint: angle [rad], speed [rad/s], effort = motor torque [N m]."""
    return float(s.motor_angle[i]), float(s.motor_velocity[i]), float(s.motor_torque[i])


def contact_values(s: Samples, i: int) -> list[float]:
    """Loaded balls, axial load [N] and mean contact angle [rad] per nut section, row-major
    (rows CONTACT_ROWS × columns CONTACT_COLUMNS)."""
    return [
        float(x)
        for row in (s.loaded_balls[i], s.axial_load[i], s.mean_contact_angle[i])
        for x in row
    ]


def array_dims(*labels: tuple[str, ...]) -> list[tuple[str, int, int]]:
    """(label, size, stride) of a row-major array whose dimension k is labelled ``labels[k]``
    (the names joined by commas), as a std_msgs/MultiArrayLayout gives them."""
    sizes = [len(names) for names in labels]
    return [
        (",".join(names), size, math.prod(sizes[k:]))
        for k, (names, size) in enumerate(zip(labels, sizes))
    ]


CONTACT_DIMS = array_dims(CONTACT_ROWS, CONTACT_COLUMNS)
SERVO_STATE_DIMS = array_dims(SERVO_STATE)


def servo_state_values(s: Samples, i: int, torque_constant: float) -> list[float]:
    """The drive's quantities named by SERVO_STATE: motor torque [N m], motor current = torque /
    K_t [A], velocity error ω* − ω [rad/s], 1.0 while the torque is at drive.torque_limit else
    0.0, following error against the commanded position [m]."""
    torque = float(s.motor_torque[i])
    return [
        torque,
        motor_current(torque, torque_constant),
        float(s.velocity_error[i]),
        float(s.torque_saturated[i]),
        following_error_value(s, i),
    ]


def following_error_value(s: Samples, i: int) -> float:
    """worktable/following_error: commanded minus actual joint position [m]."""
    return float(s.following_error()[i])
