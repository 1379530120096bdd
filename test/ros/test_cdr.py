# SPDX-License-Identifier: Apache-2.0
"""The node's direct CDR encoding (ros/cdr.py) against rclpy's serializer of the messages
convert.py builds, compared after rosbags re-encodes rclpy's (rclpy leaves padding
uninitialised): the hand-packed bytes must already be canonical, byte for byte. No node, no DDS."""

from __future__ import annotations

import pytest
from rclpy.serialization import serialize_message

from ballscrew_ros.axis import outputs
from ballscrew_ros.bag.types import canonical_cdr
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.recording import record_topics
from ballscrew_ros.ros import cdr, convert
from ballscrew_ros.session import AxisCommand, Session

ROLES = (
    "accel",
    "imu",
    "deflection",
    "pose",
    "joint_states",
    "contact",
    "following_error",
    "clock",
    "servo_state",
)
TYPES = record_topics({r: f"/{r}" for r in ROLES}, "/n").types


@pytest.fixture(scope="module")
def samples():
    s = Session(
        load_params(overrides={"integrator.dt": 1e-4}),
        command=AxisCommand(
            feed_velocity=0.1,
            load=Load(force=(10.0, -20.0, 3000.0), amplitude=(0.0, 0.0, 50.0), omega=600.0),
        ),
    )
    return s.advance(5)


# frame ids and joint names of every length modulo 8 (the padding before the first float64
# varies with them)
@pytest.mark.parametrize(
    "frame", ["", "a", "ab", "abc", "abcd", "abcde", "x_axis/base", "accelerometer"]
)
@pytest.mark.parametrize("joint", ["j", "feed_axis_joint", "x_axis/feed_axis_joint"])
@pytest.mark.parametrize("motor_joint", ["", "m", "feed_axis_motor_joint"])
def test_outputs_equal_the_serialized_messages(samples, frame, joint, motor_joint):
    frames = outputs.Frames(
        base=frame,
        imu=frame[::-1] + "_imu",
        joint=joint,
        motor_joint=motor_joint,
        torque_constant=1.7,
    )
    t_ns = 1_797_398_651_280_917_637
    ref = convert.output_messages(samples, 3, t_ns, frames, (0.1, -0.2, 9.8), True, True)
    got = cdr.output_cdr(samples, 3, t_ns, frames, (0.1, -0.2, 9.8), True, True)
    assert [r for r, _ in got] == [r for r, _ in ref]
    # servo/state only with a motor joint (servo mode)
    assert {r for r, _ in got} == set(ROLES) - ({"servo_state"} if not motor_joint else set())
    for (role, msg), (_, data) in zip(ref, got):
        assert data == canonical_cdr(serialize_message(msg), TYPES[role]), role


def test_skipped_roles_are_not_packed_and_the_rest_are_unchanged(samples):
    """The node skips the lazy outputs nobody takes: exactly those are missing, in order."""
    frames = outputs.Frames(base="base", imu="imu", joint="j", motor_joint="m", torque_constant=1.7)
    every = cdr.output_cdr(samples, 2, 123, frames, (0.0, 0.0, 9.8), True, True)
    some = cdr.output_cdr(
        samples, 2, 123, frames, (0.0, 0.0, 9.8), True, True, skip={"imu", "contact", "servo_state"}
    )
    assert some == [(r, d) for r, d in every if r not in {"imu", "contact", "servo_state"}]
    assert len(some) == len(every) - 3
