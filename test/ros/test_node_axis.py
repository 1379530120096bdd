# SPDX-License-Identifier: Apache-2.0
"""The feed_axis node in a real process, driven and observed over ROS (domain offsets 60–70):
what only a process shows (a params file read at start, parameters over the service, /clock,
the reset service, DDS delivery of commands and their rejection counted in /diagnostics). The
axis' behaviour under each command (velocity, force, timeout, travel and acceleration limits,
the rejection reasons) is tested in-process on the model's clock: test/axis/test_driver_*.py.

The node runs with speed_factor 0 (as fast as possible) and a coarse Newmark step
(model.integrator.dt = 1e-4 s) so each test covers a few hundred ms of model time quickly; all
waits are in model time (message stamps), never in wall time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from domains import domain
from geometry_msgs.msg import AccelStamped, PointStamped, TwistStamped, WrenchStamped
from node_harness import AxisProcess, Probe, diag_values, stamp_s
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.duration import Duration
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ballscrew_ros.analysis.calibrate import write_params
from ballscrew_ros.model.build import build_model
from ballscrew_ros.params import load_params


@pytest.fixture
def axis(tmp_path):
    """start(domain_id, *params) → (AxisProcess, Probe); both stopped at the end."""
    started = []

    def start(domain_id: int, *params: str):
        proc = AxisProcess(
            domain_id, tmp_path / f"axis-{domain_id}.log", "speed_factor:=0.0", *params
        )
        probe = Probe(domain_id)
        started.append((proc, probe))
        return proc, probe

    yield start
    for proc, probe in started:
        probe.close()
        assert proc.stop() == 0, proc.log()


def twist(v: float) -> TwistStamped:
    m = TwistStamped()
    m.twist.linear.z = v
    return m


def wrench(fz: float) -> WrenchStamped:
    m = WrenchStamped()
    m.wrench.force.z = fz
    return m


def last_time(probe: Probe, topic: str) -> float:
    m = probe.latest(topic)
    return stamp_s(m) if m is not None else -1.0


def position(probe: Probe) -> float:
    """The newest joint position received (what a wait polls: a fast node's joint states pile
    up, and converting them all per poll starved the probe under load)."""
    return float(probe.latest("/joint_states").position[0])


def until_model_time(probe: Probe, proc: AxisProcess, topic: str, t: float) -> None:
    probe.wait_for(
        lambda: last_time(probe, topic) >= t, f"model time {t:.3f} s on {topic}", axis=proc
    )


def joints(probe: Probe) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stamps, positions and velocities of the received joint states."""
    got = probe.got("/joint_states")
    return (
        np.array([stamp_s(m) for m in got]),
        np.array([m.position[0] for m in got]),
        np.array([m.velocity[0] for m in got]),
    )


def start_axis(axis, domain_id: int, *params: str):
    # joint_states kept 1000 deep for a probe that falls behind a node running as fast as it can
    proc, probe = axis(
        domain_id, "pose_rate:=1000", "qos_overrides./joint_states.publisher.depth:=1000", *params
    )
    probe.subscribe(JointState, "/joint_states")
    probe.subscribe(DiagnosticArray, "/diagnostics")
    until_model_time(probe, proc, "/joint_states", 0.001)
    return proc, probe


def test_node_runs_a_calibrated_parameter_file_and_reports_both_preload_forms(axis, tmp_path):
    """A params.yaml as ballscrew-calibrate writes it (stiffness scale and interference) as the
    node's model_params_file: /diagnostics gives the preload in both forms, the force being the
    one the static model derives (issue 13)."""
    params_file = tmp_path / "params.yaml"
    write_params(
        params_file, {"contact": {"stiffness_scale": 0.85}, "preload": {"interference": 3.0e-6}}
    )
    proc, probe = start_axis(axis, domain(70), f"model_params_file:={params_file}")
    probe.wait_for(lambda: probe.got("/diagnostics"), "/diagnostics", axis=proc)
    d = diag_values(probe.got("/diagnostics")[-1])
    model = build_model(load_params(params_file))
    assert d["preload_given"] == "interference" and d["contact_stiffness_scale"] == "0.85"
    assert float(d["preload_interference_um"]) == pytest.approx(3.0, abs=1e-6)
    assert float(d["preload_axial_N"]) == pytest.approx(model.preload_force, abs=1e-3)
    assert model.preload_force != pytest.approx(load_params().preload.axial_preload, rel=0.01)


def test_bad_messages_are_counted_in_diagnostics_and_logged(axis):
    """Over DDS: a bad cmd_vel, a bad cmd_force, and a joint_trajectory and a cmd_position whose
    bytes end early (a raw publisher's: the node reads the bytes itself; rmw dropped such a
    message silently) are rejected, counted in /diagnostics with the last reason and summarised
    in the log (throttled); a good command after them applies. Each field's check, the
    reasons and the counts: test/axis/test_driver_guards.py, test_trajectory_message.py."""
    proc, probe = start_axis(axis, domain(65), "command_timeout:=0.0")
    probe.publisher(TwistStamped, "cmd_vel").publish(twist(math.nan))
    probe.publisher(WrenchStamped, "cmd_force").publish(wrench(1e6))  # past limits.max_force
    whole = serialize_message(
        JointTrajectory(
            joint_names=["feed_axis_joint"], points=[JointTrajectoryPoint(positions=[0.3])] * 3
        )
    )
    probe.publisher(JointTrajectory, "joint_trajectory").publish(whole[:128])  # in points[2]
    probe.publisher(PointStamped, "cmd_position").publish(serialize_message(PointStamped())[:20])

    def rejected() -> int:
        got = probe.got("/diagnostics")
        return int(diag_values(got[-1])["rejected_messages"]) if got else 0

    probe.wait_for(lambda: rejected() >= 4, "4 rejections in /diagnostics", axis=proc)
    reasons = (
        "twist.linear.z = nan is not finite",
        "wrench.force.z = 1e+06 N exceeds limits.max_force = 20000 N",
        "the message ends early (128 bytes)",
        "geometry_msgs/msg/PointStamped: the message cannot be decoded: ",  # rosbags' reason
    )
    last = diag_values(probe.got("/diagnostics")[-1])["last_rejection"]
    assert any(last.startswith(r) for r in reasons), last
    for r in reasons:  # the log's reports are throttled (one each 2 s)
        probe.wait_for(lambda r=r: f"not applied: {r}" in proc.log(), r, axis=proc)
    z_start = joints(probe)[1][0]
    probe.publisher(TwistStamped, "cmd_vel").publish(twist(0.01))  # a good one applies
    # travel, not the speed: at speed_factor 0 the move may be over (the soft limit) before a
    # probe on a loaded machine gets a message of it; the travel stays
    probe.wait_for(lambda: position(probe) > z_start + 1e-3, "the good command", axis=proc)
    assert np.all(np.isfinite(joints(probe)[1]))


def _set(probe: Probe, **values) -> list:
    req = SetParameters.Request()
    for name, value in values.items():
        name = name.replace("__", ".")
        if isinstance(value, list):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=value)
        elif isinstance(value, int):
            pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
        else:
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        req.parameters.append(Parameter(name=name, value=pv))
    return probe.answer(SetParameters, "/feed_axis/set_parameters", req).results


def test_parameter_validation_over_the_service(axis):
    proc, probe = start_axis(axis, domain(66))
    probe.subscribe(AccelStamped, "/worktable/accel")
    (r,) = _set(probe, excitation__amplitude=[0.0, 0.0, 1e7])
    assert not r.successful and "excitation.amplitude[z]" in r.reason
    (r,) = _set(probe, excitation__amplitude=[0.0, 30.0])
    assert not r.successful and "excitation.amplitude" in r.reason
    (r,) = _set(probe, speed_factor=-1.0)
    assert not r.successful
    (r,) = _set(probe, publish_rate=500)
    assert not r.successful and "read-only" in r.reason
    (r,) = _set(probe, limits__max_speed=0.0)
    assert not r.successful
    r1, r2 = _set(probe, excitation__amplitude=[0.0, 0.0, 30.0], excitation__frequency=200.0)
    assert r1.successful and r2.successful, (r1.reason, r2.reason)
    # the fixture runs as fast as it can (speed_factor 0), so what the probe has received
    # lags the model by up to a few tenths of a second of model time: look well past that
    t0 = last_time(probe, "/worktable/accel")
    until_model_time(probe, proc, "/worktable/accel", t0 + 1.0)
    t1 = last_time(probe, "/worktable/accel")
    got = [m for m in probe.got("/worktable/accel") if stamp_s(m) > t1 - 0.05]
    a = np.array([m.accel.linear.z for m in got])
    assert a.size > 20 and a.std() > 0.1  # 30 N on ~58 kg: ~0.5 m/s² amplitude


def test_speed_factor_zero_publishes_clock(axis):
    # both kept 1000 deep for a probe that falls behind a node running as fast as it can
    proc, probe = axis(
        domain(67),
        "publish_clock:=true",
        "qos_overrides./clock.publisher.depth:=1000",
        "qos_overrides./worktable/imu.publisher.depth:=1000",
    )
    probe.subscribe(Clock, "/clock")
    probe.subscribe(Imu, "/worktable/imu")
    probe.wait_for(lambda: len(probe.got("/clock")) >= 200, "200 /clock messages", axis=proc)
    ns = np.array([m.clock.sec * 1_000_000_000 + m.clock.nanosec for m in probe.got("/clock")])
    gaps = np.diff(ns)
    assert gaps.min() > 0
    assert np.all(ns % 1_000_000 == 0)  # on the 1 ms output grid
    # one per output period is tested in-process (test/axis/test_driver_outputs.py): how many
    # of them a probe gets from a node running as fast as it can depends on the machine's load
    imu = {
        m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        for m in probe.got("/worktable/imu")
    }
    assert len(imu & set(ns.tolist())) > 0.5 * len(ns)


def test_reset_service(axis):
    proc, probe = start_axis(axis, domain(68), "command_timeout:=0.0")
    z_start = joints(probe)[1][0]
    probe.publisher(TwistStamped, "cmd_vel").publish(twist(0.05))
    probe.wait_for(lambda: position(probe) > z_start + 1e-3, "1 mm of travel", axis=proc)
    res = probe.answer(Trigger, "/feed_axis/reset", Trigger.Request())
    assert res.success, res.message
    # the answer says the reset is queued; the probe may still be receiving periods from before
    # it (the node runs ahead of its subscribers at speed_factor 0), so wait for the reset itself
    probe.wait_for(lambda: abs(position(probe) - z_start) < 1e-7, "the start position", axis=proc)
    until_model_time(probe, proc, "/joint_states", last_time(probe, "/joint_states") + 0.02)
    t, z, vel = joints(probe)
    assert np.all(np.diff(t) > 0)  # model time goes on across the reset
    assert abs(z[-1] - z_start) < 1e-7 and abs(vel[-1]) < 1e-6


def test_a_command_whose_publisher_is_gone_is_applied(axis):
    """`ros2 topic pub --once`: one command, then the publisher is gone; the simulation thread,
    which takes the commands itself, still applies it. No settling time after the match: the
    publisher may come and go before the node has looked at who publishes (a busy machine),
    and the command, in the node's reader once acknowledged, is taken all the same."""
    proc, probe = start_axis(axis, domain(69), "command_timeout:=0.0")
    z_start = joints(probe)[1][0]
    pub = probe.node.create_publisher(TwistStamped, "cmd_vel", 10)
    probe.wait_for(lambda: pub.get_subscription_count() > 0, "the node's cmd_vel", axis=proc)
    pub.publish(twist(0.02))
    assert pub.wait_for_all_acked(Duration(seconds=60)), "the node's reader did not acknowledge"
    probe.node.destroy_publisher(pub)
    # the travel it made, which stays: at speed_factor 0 the whole move to the soft limit may
    # be over before a probe on a loaded machine takes one message of it (a run did so)
    probe.wait_for(lambda: position(probe) > z_start + 1e-2, "1 cm of travel", axis=proc)
