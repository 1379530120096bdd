# SPDX-License-Identifier: Apache-2.0
"""The feed_axis node in a real process, driven and observed over ROS (domain offsets 60–70).

The node runs with speed_factor 0 (as fast as possible) and a coarse Newmark step
(model.integrator.dt = 1e-4 s) so each test covers a few hundred ms of model time quickly; all
waits are in model time (message stamps), never in wall time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from domains import domain
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
from node_harness import AxisProcess, Probe, diag_values, stamp_s
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from ballscrew_ros.analysis.calibrate import write_params
from ballscrew_ros.model.build import build_model
from ballscrew_ros.params import load_params
from ballscrew_ros.session import AxisCommand, Session, default_limits

TEST_PARAMS = load_params(overrides={"integrator.dt": 1e-4})


@pytest.fixture
def axis(tmp_path):
    """start(domain_id, *params) → (AxisProcess, Probe); both stopped at the end."""
    started = []

    def start(domain_id: int, *params: str):
        proc = AxisProcess(domain_id, tmp_path / f"axis-{domain_id}.log", "speed_factor:=0.0",
                           *params)
        probe = Probe(domain_id)
        started.append((proc, probe))
        return proc, probe
    yield start
    for proc, probe in started:
        probe.close()
        assert proc.stop() == 0, proc.log()


def twist(v: float, frame: str = "", stamp: Time | None = None) -> TwistStamped:
    m = TwistStamped()
    m.header.frame_id = frame
    if stamp is not None:
        m.header.stamp = stamp
    m.twist.linear.z = v
    return m


def wrench(fz: float, frame: str = "") -> WrenchStamped:
    m = WrenchStamped()
    m.header.frame_id = frame
    m.wrench.force.z = fz
    return m


def last_time(probe: Probe, topic: str) -> float:
    got = probe.got(topic)
    return stamp_s(got[-1]) if got else -1.0


def until_model_time(probe: Probe, proc: AxisProcess, topic: str, t: float) -> None:
    probe.wait_for(lambda: last_time(probe, topic) >= t, f"model time {t:.3f} s on {topic}",
                   axis=proc)


def joints(probe: Probe) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stamps, positions and velocities of the received joint states."""
    got = probe.got("/joint_states")
    return (np.array([stamp_s(m) for m in got]), np.array([m.position[0] for m in got]),
            np.array([m.velocity[0] for m in got]))


def start_axis(axis, domain_id: int, *params: str):
    # joint_states kept 1000 deep for a probe that falls behind a node running as fast as it can
    proc, probe = axis(domain_id, "pose_rate:=1000",
                       "qos_overrides./joint_states.publisher.depth:=1000", *params)
    probe.subscribe(JointState, "/joint_states")
    probe.subscribe(DiagnosticArray, "/diagnostics")
    until_model_time(probe, proc, "/joint_states", 0.001)
    return proc, probe


def test_velocity_command_integrates_to_position(axis):
    """After the ramp, the table advances v·Δt: the dynamic displacement z_w changes by less than
    5 µm over 0.1 s (the inertial load of the ramp is ~1 µm), so |Δz − vΔt| < 5 µm."""
    # the kinematic axis: v·Δt exactly (the servo drive follows a ramp with its velocity loop's
    # settling, test/model/test_drive.py)
    proc, probe = start_axis(axis, domain(60), "command_timeout:=0.0",
                             "model.drive.model:=kinematic")
    v = 0.05
    probe.publisher(TwistStamped, "cmd_vel").publish(twist(v))
    probe.wait_for(lambda: joints(probe)[2].max() >= 0.999 * v, "the commanded speed", axis=proc)
    t_reached = joints(probe)[0][np.argmax(joints(probe)[2] >= 0.999 * v)]
    until_model_time(probe, proc, "/joint_states", t_reached + 0.12)
    t, z, _ = joints(probe)
    i1 = np.searchsorted(t, t_reached + 0.01)
    i2 = np.searchsorted(t, t_reached + 0.11)
    assert abs((z[i2] - z[i1]) - v * (t[i2] - t[i1])) < 5e-6


def test_force_moves_worktable_by_static_amount(axis):
    """A held 5000 N axial force: 0.3 s after it is applied (the ζ = 0.05 ringing has decayed)
    the table sits where the static model puts it, within 1 % + 20 nm."""
    # the kinematic axis against its static model (the servo drive at rest under a velocity
    # command holds the load with its velocity loop's integral: test/model/test_drive.py has
    # the servo's standstill stiffness)
    proc, probe = start_axis(axis, domain(61), "model.drive.model:=kinematic")
    pub = probe.publisher(WrenchStamped, "cmd_force")
    z_before = joints(probe)[1][-10:].mean()
    effort_before = probe.got("/joint_states")[-1].effort[0]
    pub.publish(wrench(5000.0))

    def applied() -> list:
        return [m for m in probe.got("/joint_states") if abs(m.effort[0] - effort_before) > 1000]
    probe.wait_for(lambda: applied(), "the force in joint_states effort", axis=proc)
    t_applied = stamp_s(applied()[0])
    until_model_time(probe, proc, "/joint_states", t_applied + 0.3)
    t, z, _ = joints(probe)
    z_after = z[t >= t[-1] - 0.03].mean()
    static = (Session(TEST_PARAMS, command=AxisCommand(force=(0, 0, 5000.0))).state.q[2]
              - Session(TEST_PARAMS).state.q[2])
    assert abs(static) > 1e-6
    assert abs((z_after - z_before) - static) < 0.01 * abs(static) + 2e-8


def test_node_runs_a_calibrated_parameter_file_and_reports_both_preload_forms(axis, tmp_path):
    """A params.yaml as ballscrew-calibrate writes it (stiffness scale and interference) as the
    node's model_params_file: /diagnostics gives the preload in both forms, the force being the
    one the static model derives (issue 13)."""
    params_file = tmp_path / "params.yaml"
    write_params(params_file, {"contact": {"stiffness_scale": 0.85},
                               "preload": {"interference": 3.0e-6}})
    proc, probe = start_axis(axis, domain(70), f"model_params_file:={params_file}")
    probe.wait_for(lambda: probe.got("/diagnostics"), "/diagnostics", axis=proc)
    d = diag_values(probe.got("/diagnostics")[-1])
    model = build_model(load_params(params_file))
    assert d["preload_given"] == "interference" and d["contact_stiffness_scale"] == "0.85"
    assert float(d["preload_interference_um"]) == pytest.approx(3.0, abs=1e-6)
    assert float(d["preload_axial_N"]) == pytest.approx(model.preload_force, abs=1e-3)
    assert model.preload_force != pytest.approx(load_params().preload.axial_preload, rel=0.01)


def test_command_timeout_ramps_to_zero_and_holds(axis):
    proc, probe = start_axis(axis, domain(62), "command_timeout:=0.05")
    probe.publisher(TwistStamped, "cmd_vel").publish(twist(0.02))
    probe.wait_for(lambda: joints(probe)[2].max() >= 0.019, "motion", axis=proc)
    t_moving = joints(probe)[0][np.argmax(joints(probe)[2] >= 0.019)]
    # the servo's position loop settles the table on the stopped set-point with 1/Kv = 33 ms:
    # 0.15 s after the stop it still crept 1.1 µm in 50 ms (seen), 0.35 s after, nm
    until_model_time(probe, proc, "/joint_states", t_moving + 0.4)
    t, z, vel = joints(probe)
    moving = t[vel > 0.01]
    assert moving[-1] - moving[0] < 0.05 + 0.01      # moved for at most the timeout
    tail = t >= t[-1] - 0.05
    assert np.abs(vel[tail]).max() < 1e-3             # and holds
    assert np.ptp(z[tail]) < 1e-6
    probe.wait_for(lambda: probe.got("/diagnostics") and "timeout" in diag_values(
        probe.got("/diagnostics")[-1])["limited_now"], "timeout in /diagnostics", axis=proc)


def test_soft_travel_limit_stops_the_axis(axis):
    """0.2 m/s towards the far limit: the axis stops at travel_max (the servo's stopping
    distance includes the period it decides for, so it does not overshoot)."""
    travel_max = default_limits(TEST_PARAMS).travel_max
    start = 0.93
    # the kinematic axis, to the µm (the servo drive's table stops a few µm further on)
    proc, probe = start_axis(axis, domain(63), "command_timeout:=0.0", f"start_position:={start}",
                             "model.drive.model:=kinematic")
    probe.publisher(TwistStamped, "cmd_vel").publish(twist(0.2))
    probe.wait_for(lambda: joints(probe)[2].max() > 0.1, "motion", axis=proc)
    t0 = last_time(probe, "/joint_states")
    until_model_time(probe, proc, "/joint_states", t0 + 0.3)
    _, z, vel = joints(probe)
    assert travel_max - 2e-3 < z[-1] < travel_max + 1e-6   # + z_w (µm)
    assert abs(vel[-1]) < 1e-3
    probe.wait_for(lambda: probe.got("/diagnostics") and int(diag_values(
        probe.got("/diagnostics")[-1])["limit_hits_travel"]) >= 1, "a travel limit hit",
        axis=proc)


def test_acceleration_limit(axis):
    """0 → 0.1 m/s at limits.max_acceleration = 2 m/s²: every 5 ms slope of the table's velocity
    stays within 10 % of the limit (dynamic velocity ~1 mm/s), and the ramp reaches it."""
    # the kinematic axis (the servo drive's table overshoots the ramp's acceleration by ~17 %)
    proc, probe = start_axis(axis, domain(64), "command_timeout:=0.0",
                             "limits.max_acceleration:=2.0", "model.drive.model:=kinematic")
    probe.publisher(TwistStamped, "cmd_vel").publish(twist(0.1))
    probe.wait_for(lambda: joints(probe)[2].max() >= 0.0999, "the commanded speed", axis=proc)
    t, _, vel = joints(probe)
    # Pairs of joint states >= 5 ms apart in model time, not 5 messages apart: at speed_factor 0
    # a busy probe may still miss messages, and a window over a gap spans the whole ramp.
    i = np.arange(len(t))
    j = np.searchsorted(t, t + 0.005 - 1e-9)
    i, j = i[j < len(t)], j[j < len(t)]
    slope = (vel[j] - vel[i]) / (t[j] - t[i])
    assert slope.max() <= 2.0 * 1.1
    inside = (vel[i] > 0.005) & (vel[j] < 0.095)   # both ends on the ramp, off its corners
    assert inside.any(), f"no two joint states 5 ms apart on the ramp: {len(t)} received"
    assert slope[inside].max() >= 2.0 * 0.9


def test_bad_messages_rejected_and_counted(axis):
    proc, probe = start_axis(axis, domain(65), "command_timeout:=0.0")
    probe.subscribe(Imu, "/worktable/imu")
    vel = probe.publisher(TwistStamped, "cmd_vel")
    force = probe.publisher(WrenchStamped, "cmd_force")
    vel.publish(twist(math.nan))
    vel.publish(twist(0.01, frame="map"))
    vel.publish(twist(0.01, stamp=Time(sec=1)))      # far from now (command_max_age 1 s)
    vel.publish(twist(5.0))                          # past limits.max_speed
    force.publish(wrench(1e6))                       # past limits.max_force
    bad_torque = wrench(0.0)
    bad_torque.wrench.torque.x = math.inf
    force.publish(bad_torque)

    def rejected() -> int:
        got = probe.got("/diagnostics")
        return int(diag_values(got[-1])["rejected_messages"]) if got else 0
    probe.wait_for(lambda: rejected() >= 6, "6 rejections in /diagnostics", axis=proc)
    fields = ("twist.linear.z", "header.frame_id", "header.stamp", "wrench.force.z",
              "wrench.torque.x")
    last = diag_values(probe.got("/diagnostics")[-1])["last_rejection"]
    assert any(f in last for f in fields), last
    assert any(f"not applied: {f}" in proc.log() for f in fields)   # warnings are throttled
    n_imu = len(probe.got("/worktable/imu"))
    vel.publish(twist(0.01))                         # a good one after the bad ones applies
    probe.wait_for(lambda: joints(probe)[2].max() >= 0.0099, "the good command", axis=proc)
    assert len(probe.got("/worktable/imu")) > n_imu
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
    assert a.size > 20 and a.std() > 0.1   # 30 N on ~58 kg: ~0.5 m/s² amplitude


def test_speed_factor_zero_publishes_clock(axis):
    # both kept 1000 deep for a probe that falls behind a node running as fast as it can
    proc, probe = axis(domain(67), "publish_clock:=true",
                       "qos_overrides./clock.publisher.depth:=1000",
                       "qos_overrides./worktable/imu.publisher.depth:=1000")
    probe.subscribe(Clock, "/clock")
    probe.subscribe(Imu, "/worktable/imu")
    probe.wait_for(lambda: len(probe.got("/clock")) >= 200, "200 /clock messages", axis=proc)
    ns = np.array([m.clock.sec * 1_000_000_000 + m.clock.nanosec for m in probe.got("/clock")])
    gaps = np.diff(ns)
    assert gaps.min() > 0
    assert np.all(ns % 1_000_000 == 0)               # on the 1 ms output grid
    assert np.mean(gaps == 1_000_000) > 0.9          # one per output period (drops aside)
    imu = {m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
           for m in probe.got("/worktable/imu")}
    assert len(imu & set(ns.tolist())) > 0.5 * len(ns)


def test_reset_service(axis):
    proc, probe = start_axis(axis, domain(68), "command_timeout:=0.0")
    z_start = joints(probe)[1][0]
    probe.publisher(TwistStamped, "cmd_vel").publish(twist(0.05))
    probe.wait_for(lambda: joints(probe)[1].max() > z_start + 1e-3, "1 mm of travel", axis=proc)
    res = probe.answer(Trigger, "/feed_axis/reset", Trigger.Request())
    assert res.success, res.message
    # the answer says the reset is queued; the probe may still be receiving periods from before
    # it (the node runs ahead of its subscribers at speed_factor 0), so wait for the reset itself
    probe.wait_for(lambda: abs(joints(probe)[1][-1] - z_start) < 1e-7, "the start position",
                   axis=proc)
    until_model_time(probe, proc, "/joint_states", last_time(probe, "/joint_states") + 0.02)
    t, z, vel = joints(probe)
    assert np.all(np.diff(t) > 0)                    # model time goes on across the reset
    assert abs(z[-1] - z_start) < 1e-7 and abs(vel[-1]) < 1e-6


def test_a_command_whose_publisher_is_gone_is_applied(axis):
    # `ros2 topic pub --once`: one command, then the publisher is gone; the simulation thread,
    # which takes the commands itself, still applies it
    proc, probe = start_axis(axis, domain(69), "command_timeout:=0.0")
    pub = probe.publisher(TwistStamped, "cmd_vel")
    pub.publish(twist(0.02))
    pub.wait_for_all_acked(Duration(seconds=10))
    probe.node.destroy_publisher(pub)
    probe.wait_for(lambda: joints(probe)[2].max() > 0.019, "the commanded speed", axis=proc)
