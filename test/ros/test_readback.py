# SPDX-License-Identifier: Apache-2.0
"""The read-back of a node's recording (program_client.series_from_bag) in bulk at the node's
fixed CDR layouts (ros/readback.py) equals reading every message through rclpy, element for
element, on recordings in the node's format (its writer, topics and cdr packing; kinematic and
servo, pose_rate 1000 and 100 Hz); a batch of messages of another layout is read per message;
a recording out of log-time order reads in log-time order. No node, no DDS (rclpy's
serialization only); the live tests read the node's own recordings the same way."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import Vector3Stamped
from rclpy.serialization import deserialize_message, serialize_message
from readback_support import assert_same, read_both
from sensor_msgs.msg import JointState

from ballscrew_ros.axis.outputs import Frames
from ballscrew_ros.bag.reader import BagMessage, bag_info, read_messages
from ballscrew_ros.bag.writer import BagWriter
from ballscrew_ros.bench.readback import FRAMES, NODE_TOPICS, synthetic_recording
from ballscrew_ros.ros import cdr, readback
from ballscrew_ros.ros.program_client import SERIES_FIELDS, series_from_bag

SECONDS = 5.0  # 5000 messages a topic at 1 kHz: more than one batch (readback.BATCH)


@pytest.mark.parametrize("pose_rate", [1000, 100])
@pytest.mark.parametrize("servo", [False, True], ids=["kinematic", "servo"])
def test_the_bulk_read_equals_rclpy_per_message(tmp_path, servo, pose_rate):
    bag = synthetic_recording(tmp_path / "bag", SECONDS, pose_rate, servo)
    in_bulk, per_message = read_both(bag)
    series = series_from_bag(bag)[0]
    assert series.t.size == SECONDS * 1000 and series.t_joint.size == SECONDS * pose_rate
    assert (series.motor_torque is not None) == servo
    # in bulk: the frames (2), the layouts' templates and each batch's first message
    assert in_bulk < 50 and per_message >= series.t.size * 2 + series.t_joint.size * 3


@pytest.mark.parametrize("frame", ["", "a", "abc", "abcde", "x_axis/base", "feed_axis_base1"])
@pytest.mark.parametrize("motor_joint", ["", "m", "feed_axis_motor_joint"])
def test_the_layouts_read_what_rclpy_reads(frame, motor_joint):
    """Every frame id and joint name length modulo 8 (the padding before the values moves)."""
    frames = Frames(base=frame, imu="imu", joint=frame + "j", motor_joint=motor_joint)
    layouts = readback.node_layouts(frames, SERIES_FIELDS)
    assert set(layouts) == set(SERIES_FIELDS) - (set() if motor_joint else {"servo_state"})
    s = readback.random_samples(3, np.random.default_rng(5))
    packed = [
        dict(cdr.output_cdr(s, i, 10**9 * i, frames, (0, 0, 9.8), True, False)) for i in range(3)
    ]
    for role, layout in layouts.items():
        cls, take = SERIES_FIELDS[role]
        batch = [p[role] for p in packed]
        got = readback.bulk_read(batch, layout)
        assert got is not None, role
        assert got.tolist() == [list(take(deserialize_message(d, cls))) for d in batch], role


def copy_bag(src: Path, dst: Path, change: Callable[[list[BagMessage]], list[BagMessage]]) -> Path:
    """``src`` with its messages as ``change`` makes them (in the order it gives)."""
    meta = bag_info(src).metadata
    with BagWriter(dst, custom_data=meta.custom_data) as bag:
        for topic in meta.topics:
            bag.add_topic(topic.name, topic.type)
        for m in change(list(read_messages(src))):
            bag.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
    return dst


def test_a_batch_of_another_layout_is_read_per_message(tmp_path):
    """A joint_states message with a second joint (another length) and a deflection message
    whose frame id has the node's length but other bytes: their batches (the first of each
    topic) are read per message through rclpy, with the odd messages' values, the others
    in bulk."""
    odd_joint = serialize_message(
        JointState(name=["feed_axis_joint", "other"], position=[0.25, 1.0], velocity=[-0.5, 2.0])
    )
    odd_deflection = Vector3Stamped()
    odd_deflection.header.frame_id = FRAMES.base[:-1] + "X"
    odd_deflection.vector.z = 3.5e-6

    def change(messages: list[BagMessage]) -> list[BagMessage]:
        out, seen = [], {"joint_states": 0, "deflection": 0}
        for m in messages:
            role = next((r for r in seen if NODE_TOPICS[r] == m.topic), None)
            if role is not None:
                seen[role] += 1
                if seen[role] == 10:
                    data = (
                        odd_joint if role == "joint_states" else serialize_message(odd_deflection)
                    )
                    m = BagMessage(m.topic, m.type, data, m.log_time_ns, m.publish_time_ns)
            out.append(m)
        return out

    original = synthetic_recording(tmp_path / "bag", SECONDS, 1000, servo=False)
    bag = copy_bag(original, tmp_path / "odd", change)
    in_bulk, per_message = read_both(bag)
    assert 2 * readback.BATCH <= in_bulk < 2 * readback.BATCH + 50 < per_message
    series = series_from_bag(bag)[0]
    assert (series.position[9], series.velocity[9], series.deflection_z[9]) == (0.25, -0.5, 3.5e-6)
    # the rest as in the node's recording
    before = series_from_bag(original)[0]
    keep = np.arange(series.t.size) != 9
    assert np.array_equal(series.position[keep], before.position[keep])
    assert np.array_equal(series.deflection_z[keep], before.deflection_z[keep])


def test_a_recording_out_of_log_time_order_is_read_in_it(tmp_path):
    """The read-back takes the file's order from mcap (its log-time ordering was 40 % of the
    reading) and orders each topic by log time itself: a bag written backwards reads as the
    bag written forwards."""
    forwards = synthetic_recording(tmp_path / "bag", 1.0, 1000, servo=True)
    backwards = copy_bag(forwards, tmp_path / "backwards", lambda m: m[::-1])
    assert next(read_messages(backwards, log_time_order=False)).log_time_ns > 0
    assert_same(series_from_bag(backwards), series_from_bag(forwards))
