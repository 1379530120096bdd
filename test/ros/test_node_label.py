# SPDX-License-Identifier: Apache-2.0
"""Issue 26 item 7, the latched topic: ``<node>/imperfections`` (std_msgs/String) carries the
label of the screw's imperfections (recording.py ``imperfection_label``), latched, so a
subscriber that joins long after the node started still gets it; and the node's bag holds it
once, under the offered QoS the publisher has, so ``ros2 bag play`` latches it again (domain
offset 47). One run (module fixture): an axis with a lead-error table that records, and a
default one in a namespace beside it."""

from __future__ import annotations

import json
import signal

import pytest
from domains import domain
from mcap.reader import make_reader
from node_harness import AxisProcess, Probe
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import Imu
from std_msgs.msg import String

from ballscrew_ros.bag.qos import parse_offered_qos, qos_from_rclpy
from ballscrew_ros.bag.reader import bag_info
from ballscrew_ros.recording import KEY_IMPERFECTIONS, KEY_ORIGIN, KEY_START

pytestmark = pytest.mark.ros

LEAD = (
    "model.imperfections.lead_error_position:=[0.0, 1.0]",
    "model.imperfections.lead_error:=[0.0, 2.0e-5]",
)
TOPIC = "/feed_axis/imperfections"
PERFECT = "/perfect/feed_axis/imperfections"
#: what a late subscriber asks for: transient_local, or a latched message is not delivered
LATE = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """(the labels a late subscriber got by topic, the lead-error axis' publisher QoS, its bag)"""
    tmp = tmp_path_factory.mktemp("label")
    bag = tmp / "run"
    axes = [
        AxisProcess(
            domain(47), tmp / "lead.log", "speed_factor:=0.0", *LEAD, f"record.path:={bag}"
        ),
        AxisProcess(
            domain(47), tmp / "perfect.log", "speed_factor:=0.0", ros=("-r", "__ns:=/perfect")
        ),
    ]
    probe = Probe(domain(47))
    try:
        for ns, axis in zip(("", "/perfect"), axes):  # both up and past their first periods
            probe.subscribe(Imu, f"{ns}/worktable/imu")
            probe.wait_for(
                lambda ns=ns: len(probe.got(f"{ns}/worktable/imu")) > 20,
                f"{ns}/worktable/imu",
                axis=axis,
            )
        labels: dict[str, list[str]] = {TOPIC: [], PERFECT: []}
        for topic in (TOPIC, PERFECT):  # only now: long after the nodes published their labels
            probe.node.create_subscription(
                String, topic, lambda m, t=topic: labels[t].append(m.data), LATE
            )
        probe.wait_for(
            lambda: all(labels.values()), "the latched labels", timeout=30.0, axis=axes[0]
        )
        offered = [
            qos_from_rclpy(info.qos_profile)
            for info in probe.node.get_publishers_info_by_topic(TOPIC)
        ]
    finally:
        probe.close()
        codes = [axis.stop(signal.SIGINT) for axis in axes]
    assert codes == [0, 0], [axis.log() for axis in axes]
    return labels, offered, bag


def test_a_late_subscriber_gets_the_label(run):
    labels, _, _ = run
    assert len(labels[TOPIC]) == 1 and len(labels[PERFECT]) == 1
    lead = json.loads(labels[TOPIC][0])
    assert lead["in_effect"] == ["lead_error"]
    assert lead["parameters"]["lead_error"] == pytest.approx([0.0, 2.0e-5], abs=1e-12)
    assert json.loads(labels[PERFECT][0])["in_effect"] == []


def test_the_bag_holds_the_label_once_latched(run):
    """Read with mcap's reader and rosbags' (neither the project's): one message, at the
    recording's first boundary, its text the custom_data label and the one the topic carried,
    on a channel whose offered QoS is transient_local, as the live publisher's is."""
    labels, offered, bag = run
    custom = bag_info(bag).metadata.custom_data
    with open(next(bag.glob("*.mcap")), "rb") as f:
        reader = make_reader(f)
        channels = [c for c in reader.get_summary().channels.values() if c.topic == TOPIC]
        got = [m for _, _, m in reader.iter_messages(topics=[TOPIC])]
    assert len(channels) == 1 and len(got) == 1
    first = int(custom[KEY_ORIGIN]) + int(custom[KEY_START])
    assert got[0].log_time == first
    recorded = parse_offered_qos(channels[0].metadata["offered_qos_profiles"])
    assert [(q.durability, q.reliability, q.history, q.depth) for q in recorded] == [
        ("transient_local", "reliable", "keep_last", 1)
    ]
    # discovery tells durability and reliability (not history and depth)
    assert [(q.durability, q.reliability) for q in offered] == [
        (q.durability, q.reliability) for q in recorded
    ]
    with AnyReader([bag]) as rb:
        texts = [
            rb.deserialize(raw, c.msgtype).data
            for c, _, raw in rb.messages(
                connections=[c for c in rb.connections if c.topic == TOPIC]
            )
        ]
    assert texts == [custom[KEY_IMPERFECTIONS]] == labels[TOPIC]
