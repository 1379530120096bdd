# SPDX-License-Identifier: Apache-2.0
"""A middleware that refuses to publish (Fast DDS returns "cannot publish data" when a subscriber
that does not keep up holds its shared-memory buffers past the writer's blocking time) costs
that message only: the simulation thread goes on, counts it in /diagnostics and warns once per
period of warnings. Seen as the simulation thread stopping in test_reset_service; here the
refusal is injected, so it happens every time: a real node in its own process, one of its
publishers wrapped so that every third message is refused."""

from __future__ import annotations

from domains import domain
from node_harness import run_node_script

DOMAIN = domain(58)

SCRIPT = r"""
import json, threading, time
import rclpy
from ballscrew_ros.node_settings import NODE_CONFIG
from ballscrew_ros.ros.node import FeedAxisNode
from ballscrew_ros.ros.rclpy_private import RCLError

class Refusing:
    def __init__(self, pub):
        self.pub, self.topic_name, self.calls = pub, pub.topic_name, 0
    def get_subscription_count(self):
        return 1   # a subscriber (one that does not keep up): the node publishes to it
    def publish(self, data):
        self.calls += 1
        if self.calls % 3 == 0:
            raise RCLError("Failed to publish: cannot publish data, at rmw_publish.cpp:120")
        self.pub.publish(data)

rclpy.init(args=["--ros-args", "--params-file", str(NODE_CONFIG), "-p", "speed_factor:=0.0",
                 "-p", "model.integrator.dt:=0.0001", "-p", "servo.cycle:=0.0005"])
node = FeedAxisNode()
refusing = node.publishers_by_role["deflection"] = Refusing(node.publishers_by_role["deflection"])
node.prepare(threading.Event())
node.start()
time.sleep(2.0)
alive = node.running
node.stop()
print(json.dumps({"alive": alive, "failures": node.report.publish_failures,
                  "calls": refusing.calls, "periods": node.driver.steps}), flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def test_a_refused_message_is_counted_and_the_model_goes_on():
    got, log = run_node_script(SCRIPT, DOMAIN)
    assert got["alive"], log
    assert got["periods"] > 100 and got["calls"] == got["periods"]  # deflection every period
    assert got["failures"] == got["calls"] // 3
    warnings = [line for line in log.splitlines() if "message not published" in line]
    assert 1 <= len(warnings) <= 2, log  # once per WARN_PERIOD (2 s)
    assert "/worktable/deflection" in warnings[0] and "publish_failures" in warnings[0]
