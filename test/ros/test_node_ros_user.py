# SPDX-License-Identifier: Apache-2.0
"""The node as a ROS 2 user meets it (issue 22; domains from offsets 60-69): the stamps start on
the ROS timeline once the node is up, their lag behind ROS time is reported, a command stamped
with the twin's own stamp is fresh however far the model lags, an idle axis is OK and each axis
is named by its joint in /diagnostics, a remapped joint_states is where the node publishes."""

from __future__ import annotations

import re

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from domains import domain
from geometry_msgs.msg import TwistStamped
from node_harness import AxisProcess, Probe, diag_values
from sensor_msgs.msg import Imu, JointState

#: a log line of the node: rclpy's default format, "[LEVEL] [seconds] [name]: text"
LOG_LINE = re.compile(r"\[(\w+)\] \[(\d+\.\d+)\] \[[\w./]+\]: (.*)")


def _log_time_ns(log: str, text: str) -> int:
    """ROS time of the node's first log line that contains ``text``."""
    for _level, t, message in LOG_LINE.findall(log):
        if text in message:
            sec, _, frac = t.partition(".")
            return int(sec) * 1_000_000_000 + int(frac.ljust(9, "0")[:9])
    raise AssertionError(f"no log line with {text!r}:\n{log}")


def _status(msg: DiagnosticArray) -> DiagnosticStatus:
    return msg.status[0]


def test_stamps_start_when_the_node_runs_and_an_idle_axis_is_ok(tmp_path):
    """Items 2 and 7: the stamp origin is taken after the model is ready (not when the node was
    constructed, 0.5-1.6 s earlier), and /diagnostics says stamp_lag_s; an idle axis with a
    command timeout never sent a cmd_vel: nothing limited, no timeout warning in the log, and
    its hardware_id is its joint. (Its level may be WARN only for load: behind real time.)"""
    proc = AxisProcess(
        domain(60),
        tmp_path / "axis.log",
        "speed_factor:=1.0",
        "command_timeout:=0.05",
        "diagnostics_period:=0.2",
    )
    probe = Probe(domain(60))
    try:
        probe.subscribe(DiagnosticArray, "/diagnostics")
        probe.wait_for(lambda: len(probe.got("/diagnostics")) >= 3, "three diagnostics", axis=proc)
        diags = probe.got("/diagnostics")
    finally:
        probe.close()
        code = proc.stop()
    log = proc.log()
    assert code == 0, log
    ready = _log_time_ns(log, "model ready")
    values = diag_values(diags[-1])
    assert int(values["stamp_origin_ns"]) > ready, (values["stamp_origin_ns"], ready)
    float(values["stamp_lag_s"])  # a number off /clock
    for msg in diags:
        status = _status(msg)
        assert "limited" not in status.message, status.message
        assert diag_values(msg)["limited_now"] == "none"
        assert status.hardware_id == "feed_axis_joint"
        if status.level != DiagnosticStatus.OK:
            assert "behind real time" in status.message, status.message
    assert "no fresh cmd_vel" not in log, log


def test_a_lagging_model_is_an_error_and_its_own_stamps_stay_fresh(tmp_path):
    """Items 2 and 3: a model far slower than real time (the numpy reference at dt = 1 µs, a
    thousand Newton steps per output period) lags ROS time by more and more: stamp_lag_s grows
    past max_lag (WARN) and past the second threshold (ERROR, named in the message); a cmd_vel
    stamped with the twin's latest joint_states stamp, seconds behind ROS time, is applied, not
    refused as too old (command_max_age 0.2 s), and so is one stamped with ROS time; one old on
    both clocks is refused; under a namespace, hardware_id is ns/joint."""
    proc = AxisProcess(
        domain(61),
        tmp_path / "axis.log",
        "speed_factor:=1.0",
        "backend:=reference",
        "model.integrator.dt:=0.000001",
        "max_lag:=0.01",
        "cmd_vel_stamped:=true",
        "command_max_age:=0.2",
        "command_timeout:=0.0",
        "pose_rate:=1000",
        "diagnostics_period:=0.2",
        ros=("-r", "__ns:=/x_axis"),
    )
    probe = Probe(domain(61))
    try:
        probe.subscribe(DiagnosticArray, "/diagnostics")
        probe.subscribe(JointState, "/x_axis/joint_states")
        cmd = probe.publisher(TwistStamped, "/x_axis/cmd_vel")

        def lag(msg: DiagnosticArray) -> float:
            return float(diag_values(msg)["stamp_lag_s"])

        probe.wait_for(
            lambda: any(
                _status(m).level == DiagnosticStatus.ERROR for m in probe.got("/diagnostics")
            ),
            "an ERROR",
            axis=proc,
        )
        states = probe.got("/x_axis/joint_states")
        twin_stamp = probe.got("/x_axis/joint_states")[-1].header.stamp
        # the twin's own stamp, then this node's ROS time: both fresh, applied in turn
        for v, stamp in ((0.001, twin_stamp), (0.002, probe.node.get_clock().now().to_msg())):
            m = TwistStamped()
            m.header.stamp = stamp
            m.twist.linear.z = v
            cmd.publish(m)
        probe.wait_for(
            lambda: diag_values(probe.got("/diagnostics")[-1])["commanded_velocity_m_s"] == "0.002",
            "the command applied",
            axis=proc,
        )
        last = probe.got("/diagnostics")[-1]
        stale = TwistStamped()  # old on both clocks: refused
        stale.header.stamp.sec = twin_stamp.sec - 5
        stale.twist.linear.z = 0.003
        cmd.publish(stale)
        probe.wait_for(
            lambda: diag_values(probe.got("/diagnostics")[-1])["rejected_messages"] == "1",
            "the stale command refused",
            axis=proc,
        )
    finally:
        probe.close()
        code = proc.stop()
    assert code == 0, proc.log()
    assert states
    diags = probe.got("/diagnostics")
    error = next(m for m in diags if _status(m).level == DiagnosticStatus.ERROR)
    assert lag(error) > 1.0 and "behind ROS time" in _status(error).message
    assert (
        any(_status(m).level == DiagnosticStatus.WARN and 0.01 < lag(m) <= 1.0 for m in diags)
        or lag(diags[0]) > 1.0
    )  # the first window may already be past
    assert diag_values(last)["rejected_messages"] == "0", diag_values(last)["last_rejection"]
    assert lag(last) > 0.2  # the twin's stamp was older than command_max_age in ROS time
    assert "header.stamp" in diag_values(diags[-1])["last_rejection"]
    assert diag_values(diags[-1])["commanded_velocity_m_s"] == "0.002"
    assert {_status(m).hardware_id for m in diags} == {"x_axis/feed_axis_joint"}


def test_a_remapped_joint_states_is_where_the_node_publishes(tmp_path):
    """Item 5: the ros2_control wiring remaps the twin's joint_states to a private topic
    (launch argument joint_states_topic): the node publishes there and not on joint_states."""
    proc = AxisProcess(
        domain(62),
        tmp_path / "axis.log",
        "speed_factor:=0.0",
        ros=("-r", "joint_states:=/topic_based_joint_states"),
    )
    probe = Probe(domain(62))
    try:
        probe.subscribe(JointState, "/topic_based_joint_states")
        probe.subscribe(JointState, "/joint_states")
        probe.subscribe(Imu, "/worktable/imu")
        probe.wait_for(
            lambda: len(probe.got("/topic_based_joint_states")) > 10,
            "/topic_based_joint_states",
            axis=proc,
        )
        probe.wait_for(lambda: len(probe.got("/worktable/imu")) > 100, "imu", axis=proc)
        on_default = len(probe.got("/joint_states"))
        names = {tuple(m.name) for m in probe.got("/topic_based_joint_states")}
    finally:
        probe.close()
        code = proc.stop()
    assert code == 0, proc.log()
    assert on_default == 0
    # the prismatic joint and, the node running the servo drive, the motor's revolute joint
    assert names == {("feed_axis_joint", "feed_axis_motor_joint")}


def test_a_model_behind_max_lag_on_its_own_clock_keeps_running(tmp_path):
    """On /clock (publish_clock) the stamps are the clock, so there is no stamp lag: the
    max_lag warning of a model that falls behind the wall clock must say so, not format the
    missing lag (it killed the simulation thread of both axes in the stress suite's namespace
    run)."""
    proc = AxisProcess(
        domain(71),
        tmp_path / "axis.log",
        "speed_factor:=1.0",
        "backend:=reference",
        "model.integrator.dt:=0.000001",
        "max_lag:=0.01",
        "publish_clock:=true",
        "diagnostics_period:=0.2",
    )
    probe = Probe(domain(71))
    try:
        probe.subscribe(DiagnosticArray, "/diagnostics")
        probe.wait_for(
            lambda: "model behind the wall clock" in proc.log(), "the max_lag warning", axis=proc
        )
        seen = len(probe.got("/diagnostics"))
        probe.wait_for(
            lambda: len(probe.got("/diagnostics")) > seen + 2,
            "diagnostics after the warning",
            axis=proc,
        )
    finally:
        probe.close()
        code = proc.stop()
    log = proc.log()
    assert code == 0, log
    assert "simulation thread stopped" not in log, log
    assert "ROS time follows it on /clock" in log
    assert diag_values(probe.got("/diagnostics")[-1])["stamp_lag_s"].startswith("n/a")
