# SPDX-License-Identifier: Apache-2.0
"""The node and replay hand the driver a command's CDR bytes (read with rosbags' type store, a
joint_trajectory with numpy); in-process callers give rclpy's message objects or rosbags': the
driver must apply all three alike. Every command kind (and the applied-parameters and reset
messages replay handles) is serialized by rclpy, decoded each way and handed to three drivers on
a synthetic clock, valid and invalid messages mixed: the rejection reasons and every output
sample must be equal bit for bit (rosbags gives numpy arrays where rclpy gives array.array, a
different class for TwistStamped and Twist)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PointStamped, Twist, TwistStamped, WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ballscrew_ros.axis.driver import (
    CMD_FORCE,
    CMD_POSITION,
    CMD_VEL,
    JOINT_COMMANDS,
    JOINT_TRAJECTORY,
    AxisDriver,
    Handover,
    Received,
)
from ballscrew_ros.axis.settings import runtime_settings
from ballscrew_ros.bag import BagError
from ballscrew_ros.bag.types import decode_cdr, typestore
from ballscrew_ros.node_settings import node_defaults
from ballscrew_ros.params import load_params
from ballscrew_ros.recording import settings_from_message
from ballscrew_ros.replay import INPUT_TYPES
from ballscrew_ros.ros.recorder import settings_message
from ballscrew_ros.session import Session

DEFAULTS = node_defaults()
JOINT, MOTOR = "feed_axis_joint", "motor_joint"
PERIODS = 4  # output periods after each hand-over


def type_name(msg: object) -> str:
    """The ROS type name of an rclpy message object (geometry_msgs/msg/Twist)."""
    module = type(msg).__module__.split(".")  # geometry_msgs.msg._twist
    return f"{module[0]}/msg/{type(msg).__name__}"


def twist_stamped(v: float, frame: str = "") -> TwistStamped:
    m = TwistStamped()
    m.header.frame_id, m.twist.linear.z = frame, v
    return m


def wrench(fz: float) -> WrenchStamped:
    m = WrenchStamped()
    m.wrench.force.z = fz
    return m


def point(z: float) -> PointStamped:
    m = PointStamped()
    m.point.z = z
    return m


def trajectory(z0: float, offsets: list[float | None]) -> JointTrajectory:
    """Points 0.1 s apart for ["other", JOINT]; None = a point without positions."""
    return JointTrajectory(
        joint_names=["other", JOINT],
        points=[
            JointTrajectoryPoint(
                positions=[] if dz is None else [0.0, z0 + dz],
                time_from_start=Duration(sec=0, nanosec=(k + 1) * 100_000_000),
            )
            for k, dz in enumerate(offsets)
        ],
    )


def kinematic_commands(z0: float) -> list[tuple[str, object]]:
    """(kind, rclpy message): each kind valid and invalid, Twist and TwistStamped."""
    twist, nan_twist = Twist(), Twist()
    twist.linear.z, nan_twist.angular.y = -0.01, math.nan
    return [
        (CMD_VEL, twist_stamped(0.01)),
        (CMD_VEL, twist_stamped(0.01, "elsewhere")),
        (CMD_VEL, twist),
        (CMD_VEL, nan_twist),
        (CMD_VEL, twist_stamped(99.0)),
        (CMD_FORCE, wrench(150.0)),
        (CMD_FORCE, wrench(1e9)),
        (CMD_POSITION, point(z0 + 0.001)),
        (CMD_POSITION, point(-1.0)),
        (JOINT_COMMANDS, JointState(name=["other", JOINT], position=[0.0, z0 + 0.0005])),
        (JOINT_COMMANDS, JointState(name=[JOINT], position=[z0 + 0.0007], velocity=[0.002])),
        (JOINT_COMMANDS, JointState(name=[JOINT], velocity=[0.003])),
        (JOINT_COMMANDS, JointState(name=["other", JOINT], position=[z0])),  # count
        (JOINT_COMMANDS, JointState(name=["other"], position=[z0])),
        (JOINT_TRAJECTORY, trajectory(z0, [0.0002, 0.0004])),
        (JOINT_TRAJECTORY, trajectory(z0, [0.0002, None])),
    ]


def servo_commands(z0: float) -> list[tuple[str, object]]:
    """Servo mode's joint_commands: the position stream and the motor torque interface."""
    return [
        (JOINT_COMMANDS, JointState(name=[JOINT], position=[z0 + 0.0001])),
        (JOINT_COMMANDS, JointState(name=[JOINT], position=[z0 + 0.0002])),
        (JOINT_COMMANDS, JointState(name=[JOINT, MOTOR], effort=[0.0, 0.2])),
        (JOINT_COMMANDS, JointState(name=[JOINT, MOTOR], effort=[0.0, 1e6])),
        (JOINT_COMMANDS, JointState(name=[JOINT, MOTOR], effort=[0.0])),  # count
    ]


def decoded(msg: object) -> tuple[object, object, bytes]:
    """``msg`` through the wire: as rclpy decodes it, as rosbags does, and its bytes (as the
    node and replay hand a command to the driver)."""
    data = serialize_message(msg)
    name = type_name(msg)
    assert name in INPUT_TYPES
    return deserialize_message(data, type(msg)), decode_cdr(data, name), data


def run(driver: AxisDriver, handovers: list[Handover]) -> tuple[list[list[str]], np.ndarray]:
    """Each hand-over then PERIODS output periods: the rejection reasons and every sample (the
    nut position first)."""
    reasons, rows = [], []
    for h in handovers:
        reasons.append([r.reason for r in driver.handover(h)])
        for _ in range(PERIODS):
            out, _ = driver.advance()
            rows.append(
                np.concatenate(
                    [
                        out.nut_position,
                        out.q[0],
                        out.v[0],
                        out.a[0],
                        out.feed_velocity,
                        out.contact_force[0],
                        out.motor_torque,
                    ]
                )
            )
    return reasons, np.array(rows)


def driver(servo: bool) -> AxisDriver:
    overrides = {
        "integrator.dt": 5e-5 if servo else 1e-4,
        **({"drive.model": "servo"} if servo else {}),
    }
    session = Session(load_params(overrides=overrides), output_period=1e-3, backend="fast")
    return AxisDriver(session, runtime_settings(DEFAULTS), "", JOINT, MOTOR if servo else "")


@pytest.mark.parametrize("servo", [False, True], ids=["kinematic", "servo"])
def test_rosbags_and_rclpy_messages_drive_the_axis_alike(servo: bool) -> None:
    drivers = [driver(servo) for _ in range(3)]  # rclpy's objects, rosbags', as taken
    z0 = drivers[0].session.joint_position
    commands = servo_commands(z0) if servo else kinematic_commands(z0)
    changed = runtime_settings({**DEFAULTS, "limits.max_speed": 0.2})
    handovers: list[list[Handover]] = [[], [], []]
    for kind, msg in commands:
        for h, m in zip(handovers, decoded(msg)):
            h.append(Handover(received=[Received(kind, m, 0, None, type_name(msg))]))
    # the applied-parameters and reset messages, decoded both ways
    text_a, text_b, _ = decoded(settings_message(changed))
    _, empty_b, _ = decoded(Empty())
    assert settings_from_message(text_a) == settings_from_message(text_b) == changed
    assert isinstance(text_b.data, str) and type(empty_b).__name__.endswith("Empty")
    for h, text in zip(handovers, (text_a, text_b, text_a)):
        h.append(Handover(settings=settings_from_message(text), reset=True))
    (reasons_a, rows_a), *others = (run(d, h) for d, h in zip(drivers, handovers))
    # both valid and rejected commands were met (so equality below says something)
    assert any(reasons_a) and not all(reasons_a), reasons_a
    for reasons, rows in others:
        assert reasons == reasons_a
        np.testing.assert_array_equal(rows, rows_a)  # bit for bit
    assert np.ptp(rows_a[:, 0]) > 1e-5  # the commands moved the nut


def test_decoded_sequences_are_numpy_arrays() -> None:
    """What the validators meet from rosbags: float sequences as numpy arrays, not lists."""
    _, b, _ = decoded(JointState(name=[JOINT], position=[0.1], velocity=[], effort=[]))
    assert isinstance(b.position, np.ndarray) and b.velocity.size == 0


def test_decode_ignores_rclpys_tail_and_refuses_a_cut_message() -> None:
    """rclpy's bytes run past the message end (rosbags' own reader refuses them); a message cut
    short is a BagError naming the type, not a traceback."""
    msg = trajectory(0.1, [0.0002, 0.0004])
    data = serialize_message(msg)
    with pytest.raises(Exception, match="size mismatch"):
        typestore().deserialize_cdr(data, "trajectory_msgs/msg/JointTrajectory")
    back = decode_cdr(data, "trajectory_msgs/msg/JointTrajectory")
    assert [list(p.positions) for p in back.points] == [list(p.positions) for p in msg.points]
    with pytest.raises(
        BagError,
        match=r"^trajectory_msgs/msg/JointTrajectory: the message "
        r"cannot be decoded: ",
    ):
        decode_cdr(data[:40], "trajectory_msgs/msg/JointTrajectory")
    with pytest.raises(BagError, match="not a CDR message"):
        decode_cdr(b"\x07", "std_msgs/msg/Empty")
    # the reasons in words, not the decoder's (struct's "unpack_from requires a buffer of at
    # least 8 bytes ...", numpy's "buffer is smaller than requested size", a codec's)
    state = serialize_message(JointState(name=["j"], position=[0.1]))
    for cut in (10, 50):
        with pytest.raises(BagError, match=rf"cannot be decoded: it ends early \({cut} bytes\)$"):
            decode_cdr(state[:cut], "sensor_msgs/msg/JointState")
    named = serialize_message(JointState(name=["joint"], position=[0.1]))
    with pytest.raises(BagError, match=r"cannot be decoded: a string is not UTF-8 \(byte 0xff\)$"):
        decode_cdr(named.replace(b"joint", b"jo\xffnt"), "sensor_msgs/msg/JointState")
