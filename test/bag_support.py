# SPDX-License-Identifier: Apache-2.0
"""Helpers shared by the bag tests: sample messages, value comparison, ROS process environment."""

from __future__ import annotations

import array
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ballscrew_ros.bag import BagWriter
from ballscrew_ros.bag.types import typestore
from ballscrew_ros.ros.environment import local_ros_env

PYTHON = sys.executable
TOPICS = {
    "/axis/imu": "sensor_msgs/msg/Imu",
    "/axis/twist": "geometry_msgs/msg/TwistStamped",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/axis/state": "std_msgs/msg/Float64MultiArray",
}


def sample_message(topic: str, i: int) -> Any:
    """The i-th message of a topic; values differ per i and use the full float64 precision."""
    sec, nanosec = divmod(1_700_000_000_000_000_000 + i * 1_000_003, 1_000_000_000)
    if topic == "/axis/imu":
        m = Imu()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        m.header.frame_id = f"worktable_{i % 7}"
        m.orientation.w = 1.0 - i * 1e-12
        m.linear_acceleration.z = 9.81 + np.pi * 1e-7 * i
        m.angular_velocity.x = -1.0 / (i + 3)
        m.linear_acceleration_covariance[4] = 1e-300 * (i + 1)
        return m
    if topic == "/axis/twist":
        m = TwistStamped()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        m.twist.linear.z = 0.16 + i / 3.0
        m.twist.angular.z = -2.5e-9 * i
        return m
    if topic == "/diagnostics":
        status = DiagnosticStatus(
            level=bytes([i % 3]),
            name="ballscrew/axis",
            message=f"step {i} ünïcode",
            hardware_id="sim",
        )
        status.values = [
            KeyValue(key="contact_force_N", value=repr(1234.5 + i)),
            KeyValue(key="loaded_balls", value=str(40 + i % 5)),
        ]
        m = DiagnosticArray(status=[status] * (1 + i % 2))
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        return m
    m = Float64MultiArray(data=[float(i), i / 7.0, -1e-17 * i, 1e300] + [0.5] * (i % 4))
    m.layout.dim = [MultiArrayDimension(label="q", size=len(m.data), stride=len(m.data))]
    return m


def sample_stream(n_per_topic: int) -> list[tuple[str, int, Any]]:
    """(topic, log_time_ns, message) interleaved across the topics, times strictly rising."""
    out = []
    for i in range(n_per_topic):
        for k, topic in enumerate(TOPICS):
            out.append(
                (topic, 1_000_000_000 + (i * len(TOPICS) + k) * 250_000, sample_message(topic, i))
            )
    return out


def write_sample_bag(path: Path, per_topic: int, chunk_size: int = 16 * 1024) -> int:
    """A closed bag at ``path`` with ``per_topic`` sample messages on each of TOPICS; the count."""
    with BagWriter(path, chunk_size=chunk_size) as bag:
        for topic, msgtype in TOPICS.items():
            bag.add_topic(topic, msgtype)
        for topic, ns, msg in sample_stream(per_topic):
            bag.write(topic, serialized(msg), ns)
        return bag.message_count


def serialized(msg: Any) -> bytes:
    return serialize_message(msg)


def normalize(value: Any) -> Any:
    """rclpy and rosbags messages as plain nested dicts/lists for exact comparison."""
    if hasattr(value, "get_fields_and_field_types"):
        names = value.get_fields_and_field_types()
        return {name: normalize(getattr(value, name)) for name in names}
    if hasattr(value, "__msgtype__"):  # rosbags: the fields of the type, not its constants
        fields = typestore().fielddefs[value.__msgtype__][1]
        return {name: normalize(getattr(value, name)) for name, _ in fields}
    if isinstance(value, (np.ndarray, array.array, list, tuple)):
        return [normalize(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes) and len(value) == 1:
        return value[0]  # rclpy gives a `byte` field as bytes, rosbags as int
    return value


def anyreader_messages(bag: Path, topics: tuple[str, ...] = ()) -> list[tuple[str, int, Any]]:
    """(topic, log_time_ns, normalized message) as rosbags' AnyReader deserializes them (of
    ``topics`` only, if given)."""
    out = []
    with AnyReader([bag], default_typestore=typestore()) as reader:
        connections = [c for c in reader.connections if not topics or c.topic in topics]
        for connection, timestamp, raw in reader.messages(connections=connections):
            out.append(
                (
                    connection.topic,
                    timestamp,
                    normalize(reader.deserialize(raw, connection.msgtype)),
                )
            )
    return out


def ros_env(domain_id: int) -> dict[str, str]:
    """Environment of a ROS child process: its own domain, discovery on this machine only."""
    return local_ros_env(domain_id)


TEST_DIR = Path(__file__).resolve().parent


def child_env(domain_id: int) -> dict[str, str]:
    """ros_env plus this folder on PYTHONPATH, so a child can import bag_support."""
    env = ros_env(domain_id)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(TEST_DIR), env.get("PYTHONPATH")) if p)
    return env


def publisher_command(count: int, period: float, wait: float = 20.0) -> list[str]:
    """A real rclpy publisher process of the sample stream (count 0: until killed)."""
    return [
        PYTHON,
        "-c",
        "import bag_support; bag_support.publish_main()",
        str(count),
        str(period),
        str(wait),
    ]


def publish_main() -> None:
    """Publish sample_message(topic, i) on every topic each period, once all have subscribers."""
    import time

    import rclpy
    from rclpy.duration import Duration

    from ballscrew_ros.bag.rosmsg import message_class

    count, period, wait = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    rclpy.init()
    node = rclpy.create_node("bag_test_publisher")
    pubs = {t: node.create_publisher(message_class(ty), t, 100) for t, ty in TOPICS.items()}
    end = time.monotonic() + wait
    while time.monotonic() < end and not all(p.get_subscription_count() for p in pubs.values()):
        time.sleep(0.05)
    print("publishing", flush=True)
    i = 0
    while count == 0 or i < count:
        for topic, pub in pubs.items():
            pub.publish(sample_message(topic, i))
        i += 1
        time.sleep(period)
    for pub in pubs.values():
        pub.wait_for_all_acked(Duration(seconds=10))
    print("done", i, flush=True)
    node.destroy_node()
    rclpy.shutdown()
