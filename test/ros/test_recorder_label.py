# SPDX-License-Identifier: Apache-2.0
"""The node's recorder writes the label topic (``<node>/imperfections``) into a bag once, at its
first boundary, latched; replay copies it as recorded and does not take it for a command. In
process, no ROS graph: the Recorder class as the node makes it, read back with mcap's reader."""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu
from std_msgs.msg import String

from ballscrew_ros.bag.qos import parse_offered_qos
from ballscrew_ros.params import load_params, to_dict
from ballscrew_ros.recording import KEY_IMPERFECTIONS, LABEL, custom_data, record_topics
from ballscrew_ros.replay import replay
from ballscrew_ros.ros.recorder import Recorder

ORIGIN = 1_700_000_000_000_000_000  # ROS time of model time 0 [ns]
MS = 1_000_000
NAMES = {"imu": "/worktable/imu", "cmd_vel": "/cmd_vel", LABEL: "/feed_axis/imperfections"}


def recorded(bag: Path, topic: str) -> tuple[list, list]:
    """(the topic's channels, its messages), read with mcap's reader."""
    with open(next(bag.glob("*.mcap")), "rb") as f:
        reader = make_reader(f)
        channels = [c for c in reader.get_summary().channels.values() if c.topic == topic]
        return channels, [m for _, _, m in reader.iter_messages(topics=[topic])]


def test_a_recording_holds_the_label_once_latched_and_replay_copies_it(tmp_path):
    tree = to_dict(
        load_params(
            overrides={
                "integrator.dt": 1e-4,
                "imperfections.lead_error_position": [0.0, 1.0],
                "imperfections.lead_error": [0.0, 2e-5],
            }
        )
    )
    topics = record_topics(NAMES, "/feed_axis")
    info = custom_data({"servo.cycle": 0.0005}, tree, "reference", "/feed_axis", topics)
    rec = Recorder(str(tmp_path / "run"), 1.0, topics, info, "geometry_msgs/msg/TwistStamped")
    rec.open(0, ORIGIN)
    imu = Imu()
    for k in (1, 2, 3):  # outputs, as the node writes them: the run to replay
        imu.header.stamp.sec, imu.header.stamp.nanosec = divmod(ORIGIN + k * MS, 1_000_000_000)
        rec.write(NAMES["imu"], serialize_message(imu), ORIGIN + k * MS, ORIGIN + k * MS)
    rec.close()
    assert not rec.error
    result = replay(tmp_path / "run", tmp_path / "replayed")
    assert result.periods == 3
    for bag in ("run", "replayed"):
        channels, got = recorded(tmp_path / bag, NAMES[LABEL])
        assert len(channels) == 1 and len(got) == 1, bag
        assert got[0].log_time == ORIGIN, bag
        assert got[0].data == serialize_message(String(data=info[KEY_IMPERFECTIONS])), bag
        qos = parse_offered_qos(channels[0].metadata["offered_qos_profiles"])
        assert [(q.durability, q.depth) for q in qos] == [("transient_local", 1)], bag
    assert '"in_effect": ["lead_error"]' in info[KEY_IMPERFECTIONS]
