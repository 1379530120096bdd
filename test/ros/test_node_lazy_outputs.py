# SPDX-License-Identifier: Apache-2.0
"""Lazy outputs: an output period's topic with no subscriber is not published (the 1 kHz
topics nobody listens to cost CPU for nothing), one with a subscriber is, every period, and the
bag records both in full. A real node in its own process, two of its publishers wrapped to
count what they are asked to publish and to report a subscriber count (0 for imu, 1 for
accel); the bag read back with rosbags."""

from __future__ import annotations

from bag_support import anyreader_messages
from domains import domain
from node_harness import run_node_script

DOMAIN = domain(59)

SCRIPT = r"""
import json, sys, threading, time
import rclpy
from ballscrew_ros.node_settings import NODE_CONFIG
from ballscrew_ros.ros.node import FeedAxisNode

class Counting:
    def __init__(self, pub, subscribers):
        self.pub, self.topic_name, self.subscribers = pub, pub.topic_name, subscribers
        self.calls = 0
    def get_subscription_count(self):
        return self.subscribers
    def publish(self, data):
        self.calls += 1
        self.pub.publish(data)

rclpy.init(args=["--ros-args", "--params-file", str(NODE_CONFIG), "-p", "speed_factor:=0.0",
                 "-p", "model.integrator.dt:=0.0001", "-p", "servo.cycle:=0.0005",
                 "-p", f"record.path:={sys.argv[1]}"])
node = FeedAxisNode()
imu = node.publishers_by_role["imu"] = Counting(node.publishers_by_role["imu"], 0)
accel = node.publishers_by_role["accel"] = Counting(node.publishers_by_role["accel"], 1)
node.prepare(threading.Event())
node.start()
time.sleep(2.0)
node.stop()
print(json.dumps({"imu": imu.calls, "accel": accel.calls, "periods": node.driver.steps}),
      flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def test_an_output_without_a_subscriber_is_recorded_but_not_published(tmp_path):
    bag = tmp_path / "bag"
    got, log = run_node_script(SCRIPT, DOMAIN, str(bag))
    assert got["periods"] > 100, log
    assert got["imu"] == 0 and got["accel"] == got["periods"]
    recorded = anyreader_messages(bag, ("/worktable/imu", "/worktable/accel"))
    counts = {
        t: sum(1 for topic, _, _ in recorded if topic == t)
        for t in ("/worktable/imu", "/worktable/accel")
    }
    assert counts == {"/worktable/imu": got["periods"], "/worktable/accel": got["periods"]}
