# SPDX-License-Identifier: Apache-2.0
"""The servo node (its default drive) under a ros2_control-like position stream, in real
processes at speed_factor 1 (issue 20's check): a commander process publishes a 100 Hz
position-only joint_commands ramp with seeded random 10–40 ms gaps, as topic_based_ros2_control's
TopicBasedSystem does on a loaded machine; the node's bag, read back with rosbags, shows no
negative velocity, a steady lag behind the commands, and a following error of the position
loop's size v/K_v (not the sub-µm error against the twin's own motion of before). The
deterministic version on the driver's synthetic clock is test_driver_stream.py."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from bag_support import anyreader_messages
from domains import domain
from node_harness import AxisProcess, Probe, ros_env
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from ballscrew_ros.bag.reader import read_messages
from ballscrew_ros.node_settings import node_defaults

SPEED = 0.02  # m/s of the ramp (1.2 m/min)
SECONDS = 1.5  # model time the commander streams the ramp
KV = node_defaults()["servo.kv"]

#: the commander: a separate rclpy process, positions only, on the twin's clock (the stamps of
#: its joint_states, as the issue's ros2_control trial did, so that the machine's load does not
#: change the stream in model time; its subscription keeps only the newest state, as a controller
#: reads the latest joint state, so that a loaded start's backlog does not date its samples), with
#: gaps from a seeded generator; then it holds the last position for 0.5 s, as the stream of a
#: controller at rest goes on
COMMANDER = """
import sys
import numpy as np
import rclpy
from sensor_msgs.msg import JointState
z0, speed, seconds = map(float, sys.argv[1:4])
rclpy.init()
node = rclpy.create_node("ramp_commander")
pub = node.create_publisher(JointState, "joint_commands", 10)
now = []
node.create_subscription(JointState, "joint_states",
                         lambda m: now.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9),
                         1)
while not now or pub.get_subscription_count() == 0:
    rclpy.spin_once(node, timeout_sec=0.1)
rng = np.random.default_rng(20)
t0 = now[-1]
due, sent, position = t0, 0, z0
while now[-1] < t0 + seconds + 0.5:
    rclpy.spin_once(node, timeout_sec=0.1)
    if now[-1] >= due:
        t = now[-1] - t0
        position = z0 + speed * min(t, seconds)
        pub.publish(JointState(name=["feed_axis_joint"], position=[position]))
        sent += 1
        due = now[-1] + (rng.uniform(0.010, 0.040) if t < seconds else 0.010)
print(sent, flush=True)
node.destroy_node()
rclpy.shutdown()
"""


@pytest.mark.slow
def test_position_stream_with_random_gaps_from_a_real_commander(tmp_path):
    domain_id = domain(55)
    bag = tmp_path / "bag"
    proc = AxisProcess(
        domain_id,
        tmp_path / "axis.log",
        "speed_factor:=1.0",
        "command_timeout:=0.0",
        "command_max_age:=0.0",
        f"record.path:={bag}",
    )
    probe = Probe(domain_id)
    try:
        probe.subscribe(JointState, "/joint_states")
        probe.wait_for(lambda: len(probe.got("/joint_states")) > 10, "joint_states", axis=proc)
        z0 = probe.got("/joint_states")[-1].position[0]
        commander = subprocess.run(
            [sys.executable, "-c", COMMANDER, repr(z0), repr(SPEED), repr(SECONDS)],
            env=ros_env(domain_id),
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert commander.returncode == 0, commander.stderr
        assert int(commander.stdout.split()[-1]) > 50  # about 100 samples
    finally:
        probe.close()
        assert proc.stop() == 0, proc.log()
    # the node's outputs through rosbags; the commands as rclpy wrote them (rosbags refuses
    # rclpy's own CDR of a JointState with empty velocity and effort: 8 bytes of alignment
    # padding after the empty double sequences that it does not expect)
    messages = anyreader_messages(bag, ("/joint_states", "/worktable/following_error"))
    commands = [
        (r.log_time_ns * 1e-9, deserialize_message(r.data, JointState).position[0])
        for r in read_messages(bag, topics=["/joint_commands"])
    ]
    states = [
        (t * 1e-9, m["position"][0], m["velocity"][0])
        for topic, t, m in messages
        if topic == "/joint_states"
    ]
    errors = [
        (t * 1e-9, m["data"]) for topic, t, m in messages if topic == "/worktable/following_error"
    ]
    tc, zc = np.array(commands).T
    t, z, v = np.array(states).T
    te, fe = np.array(errors).T
    # the stream's speed in model time (the node took each sample at a model time: its bag),
    # fitted over the ramp past its first 0.5 s, the window the lag is judged in below (on a
    # loaded machine the first samples can reach the node up to 0.15 s late)
    ramp = np.flatnonzero(np.diff(zc) > 0)[-1] + 2  # the samples up to the ramp's end
    tc, zc = tc[:ramp], zc[:ramp]
    fitted = tc > tc[0] + 0.5
    speed = np.polyfit(tc[fitted], zc[fitted], 1)[0]
    assert speed == pytest.approx(SPEED, rel=0.1)
    assert v.min() > -1e-4  # never back: no unasked reversal
    assert z[-1] == pytest.approx(zc[-1], abs=2e-6)  # and it ends where sent
    # steady lag behind the commands, from 0.5 s in to the last sample: the table always
    # behind, by the fine interpolator's playout delay plus v/K_v, varying by less than 60 ms
    # of motion
    window = (t > tc[0] + 0.5) & (t < tc[-1])
    lag = np.interp(t[window], tc, zc) - z[window]
    assert lag.min() > 0.0
    assert lag.max() - lag.min() < 0.06 * speed
    # the following error topic shows the position loop's lag, v/K_v at this feed
    steady = (te > tc[0] + 0.5) & (te < tc[-1])
    assert fe[steady].min() > 1e-6
    assert fe[steady].mean() == pytest.approx(speed / KV, rel=0.3)
    print(
        f"stream: {len(tc)} samples, {speed * 1e3:.2f} mm/s in model time, lag "
        f"{lag.mean() * 1e3:.3f} mm (spread {(lag.max() - lag.min()) * 1e3:.3f} mm), "
        f"following error {fe[steady].mean() * 1e3:.3f} mm (v/K_v {speed / KV * 1e3:.3f})"
    )
