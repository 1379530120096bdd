# SPDX-License-Identifier: Apache-2.0
"""The feed_axis node in drive.model = servo (issue 20), in a real process: a positions-only
joint_trajectory is followed by the cascade servo, the following error topic shows the
position loop's lag against the commanded trajectory, joint_states carries the motor joint,
and ballscrew-replay of the node's bag reproduces its joint_states and following error exactly
(the replay builds the same cascade from the recorded servo.* parameters)."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from domains import domain
from node_harness import AxisProcess, Probe, diag_values, move_and_settle, stamp_s
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from ballscrew_ros.bag.reader import read_messages
from ballscrew_ros.model.build import build_model
from ballscrew_ros.params import load_params
from ballscrew_ros.replay import replay

KV = 20.0


def test_servo_node_follows_a_trajectory_with_the_position_loops_lag(tmp_path):
    domain_id = domain(3)
    bag = tmp_path / "bag"
    # servo.cycle 0.5 ms: a multiple of the test's coarse Newmark step (0.1 ms)
    proc = AxisProcess(domain_id, tmp_path / "axis.log", "speed_factor:=0.0", "pose_rate:=1000",
                       "command_timeout:=0.0", "model.drive.model:=servo",
                       "servo.cycle:=0.0005", f"servo.kv:={KV}", f"record.path:={bag}",
                       "qos_overrides./joint_states.publisher.depth:=1000")
    probe = Probe(domain_id)
    try:
        probe.subscribe(JointState, "/joint_states")
        move_and_settle(probe, proc, 0.01, 1.0)
    finally:
        probe.close()
        assert proc.stop() == 0, proc.log()
    errors = np.array([deserialize_message(r.data, Float64).data
                       for r in read_messages(bag, topics=["/worktable/following_error"])])
    states = [deserialize_message(r.data, JointState)
              for r in read_messages(bag, topics=["/joint_states"])]
    velocity = np.array([m.velocity[0] for m in states])
    # the motor joint beside the prismatic one: 10 mm of travel is 10/16 of a turn
    assert all(m.name == ["feed_axis_joint", "feed_axis_motor_joint"] for m in states)
    turned = states[-1].position[1] - states[0].position[1]
    assert turned == pytest.approx(2 * np.pi * 0.01 / 0.016, rel=0.01)
    assert max(abs(m.effort[1]) for m in states) > 0.5       # the motor torque, N·m
    # 10 mm in 1 s: the position loop lags v/Kv = 0.5 mm while the feed is steady
    assert np.max(errors) > 0.8 * 0.01 / KV and np.max(errors) < 1.5 * 0.01 / KV
    assert velocity.min() > -1e-4                  # never against the move's direction
    r = replay(bag, tmp_path / "replayed")
    assert r.periods > 1000
    for topic, cls in (("/joint_states", JointState), ("/worktable/following_error", Float64)):
        live, again = ([(m.log_time_ns, str(deserialize_message(m.data, cls)))
                        for m in read_messages(b, topics=[topic])]
                       for b in (bag, tmp_path / "replayed"))
        assert live == again and len(live) > 1000, topic


def test_torque_commands_through_joint_commands_effort(tmp_path):
    """joint_commands with an effort for the motor joint is a torque command (ros2_control's
    effort interface): on a frictionless axis the table accelerates at p T / J_total; a torque
    beyond drive.torque_limit is refused and counted."""
    domain_id = domain(4)
    bag = tmp_path / "bag"
    frictionless = ("model.drive.friction_preload_scale:=0.0", "model.drive.friction_rolling:=0.0",
                    "model.drive.friction_viscous:=0.0", "model.drive.friction_coulomb:=0.0")
    proc = AxisProcess(domain_id, tmp_path / "axis.log", "speed_factor:=0.0", "pose_rate:=1000",
                       "model.drive.model:=servo", "servo.cycle:=0.0005", *frictionless,
                       f"record.path:={bag}", "qos_overrides./joint_states.publisher.depth:=1000")
    probe = Probe(domain_id)
    torque = 1.0
    try:
        probe.subscribe(JointState, "/joint_states")
        probe.subscribe(DiagnosticArray, "/diagnostics")
        probe.wait_for(lambda: len(probe.got("/joint_states")) > 10, "joint_states", axis=proc)
        pub = probe.publisher(JointState, "joint_commands")
        too_much = JointState(name=["feed_axis_motor_joint"], effort=[1000.0])
        pub.publish(too_much)
        probe.wait_for(lambda: probe.got("/diagnostics") and int(diag_values(
            probe.got("/diagnostics")[-1])["rejected_messages"]) >= 1, "the refusal", axis=proc)
        pub.publish(JointState(name=["feed_axis_motor_joint"], effort=[torque]))
        probe.wait_for(lambda: probe.got("/joint_states")[-1].velocity[0] > 0.05,
                       "the table speeding up", axis=proc)
    finally:
        probe.close()
        assert proc.stop() == 0, proc.log()
    (start,) = [r.log_time_ns * 1e-9 for r in read_messages(bag, topics=["/joint_commands"])][1:]
    states = [deserialize_message(r.data, JointState)
              for r in read_messages(bag, topics=["/joint_states"])]
    t = np.array([stamp_s(m) for m in states])
    v = np.array([m.velocity[0] for m in states])
    window = (t > start + 0.02) & (t < start + 0.07)
    params = load_params(overrides={"drive.model": "servo"})
    drive = build_model(params).drive
    expected = drive.lead_per_rad * torque / drive.total_inertia(params.geometry.table_mass)
    assert np.polyfit(t[window], v[window], 1)[0] == pytest.approx(expected, rel=0.05)
