# SPDX-License-Identifier: Apache-2.0
"""Position, joint_commands and joint_trajectory inputs of the feed_axis node in a real process
(domain offsets 10–14), observed on what it publishes and records; waits are in model time (stamps).

The node runs the kinematic axis (drive.model = kinematic: the planned motion imposed, checked to
the µm), as fast as possible (speed_factor 0) with the coarse test step, and records
itself, so the model time at which it took a command is read from its bag (the recorded
command's log_time) rather than guessed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from domains import domain
from geometry_msgs.msg import AccelStamped, PointStamped, TwistStamped
from node_harness import AxisProcess, Probe, diag_values, stamp_s
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ballscrew_ros.axis.driver import CMD_VEL, AxisDriver, Handover, Received
from ballscrew_ros.axis.settings import Settings, runtime_settings
from ballscrew_ros.bag.reader import read_messages
from ballscrew_ros.node_settings import default_profile, node_defaults
from ballscrew_ros.params import load_params
from ballscrew_ros.replay import replay
from ballscrew_ros.session import Session, default_limits

FRAME = "feed_axis_base"      # the node's base frame (frame_id)
LIMITS = default_profile()    # the node's defaults: servo.max_velocity, _acceleration, _jerk


@pytest.fixture
def axis(tmp_path):
    started = []

    def start(domain_id: int, *params: str, record: bool = False):
        extra = (f"record.path:={tmp_path / 'bag'}",) if record else ()
        topics = ((JointState, "/joint_states"), (AccelStamped, "/worktable/accel"),
                  (DiagnosticArray, "/diagnostics"), (Float64, "/worktable/following_error"))
        # keep 1000 messages for a probe that falls behind a node running as fast as it can
        deep = tuple(f"qos_overrides.{topic}.publisher.depth:=1000" for _, topic in topics)
        # the kinematic axis: these check its planned motion to the µm and the profile's limits
        # (the servo drive, the node's default, follows with the position loop's lag:
        # test_node_drive.py, test_node_stream.py)
        proc = AxisProcess(domain_id, tmp_path / f"axis-{domain_id}.log", "speed_factor:=0.0",
                           "pose_rate:=1000", "command_timeout:=0.0",
                           "model.drive.model:=kinematic", *deep, *extra, *params)
        probe = Probe(domain_id)
        for msg_type, topic in topics:
            probe.subscribe(msg_type, topic)
        started.append((proc, probe))
        until(probe, proc, 0.001)
        return proc, probe
    yield start
    for proc, probe in started:
        probe.close()
        assert proc.stop() == 0, proc.log()


def now(probe: Probe) -> float:
    got = probe.got("/joint_states")
    return stamp_s(got[-1]) if got else -1.0


def until(probe: Probe, proc: AxisProcess, t: float) -> None:
    probe.wait_for(lambda: now(probe) >= t, f"model time {t:.3f} s", axis=proc)


def joints(probe: Probe) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    got = probe.got("/joint_states")
    return (np.array([stamp_s(m) for m in got]), np.array([m.position[0] for m in got]),
            np.array([m.velocity[0] for m in got]))


def point(z: float) -> PointStamped:
    m = PointStamped()
    m.point.z = z
    return m


def trajectory(points: list[tuple[float, float, float | None]],
               joint: str = "feed_axis_joint") -> JointTrajectory:
    m = JointTrajectory()
    m.joint_names = [joint]
    for t, p, v in points:
        pt = JointTrajectoryPoint(positions=[p], velocities=[] if v is None else [v])
        pt.time_from_start = Duration(sec=int(t), nanosec=round((t % 1) * 1e9))
        m.points.append(pt)
    return m


def rejected(probe: Probe) -> int:
    got = probe.got("/diagnostics")
    return int(diag_values(got[-1])["rejected_messages"]) if got else 0


def taken_at(bag, topic: str) -> list[float]:
    """Model times [s] at which the node took the commands recorded on ``topic``."""
    return [m.log_time_ns * 1e-9 for m in read_messages(bag, topics=[topic])]


def assert_replay_exact(bag, out) -> None:
    """ballscrew-replay of the node's bag gives the recorded joint_states and following error
    exactly (the motion commands go through the driver the replay shares)."""
    r = replay(bag, out)
    assert r.periods > 100
    for topic, cls in (("/joint_states", JointState), ("/worktable/following_error", Float64)):
        live, again = ([(m.log_time_ns, str(deserialize_message(m.data, cls)))
                        for m in read_messages(b, topics=[topic])] for b in (bag, out))
        assert live == again and len(live) > 100, topic


def test_position_step_ends_on_target_within_the_limits(axis, tmp_path):
    proc, probe = axis(domain(10), record=True)
    z0 = joints(probe)[1][-1]
    probe.publisher(PointStamped, "cmd_position").publish(point(z0 + 0.010))
    probe.wait_for(lambda: joints(probe)[2].max() > 0.01, "motion", axis=proc)
    t_start = joints(probe)[0][np.argmax(joints(probe)[2] > 1e-3)]
    until(probe, proc, t_start + 0.4)
    _, z, v = joints(probe)
    assert abs(z[-1] - (z0 + 0.010)) < 1e-6
    # published velocity (feed + dynamic) and acceleration within the limits; the dynamic part
    # of the published values is the drive's vibration, a few parts in a thousand here
    got = probe.got("/worktable/accel")
    acc = np.array([m.accel.linear.z for m in got])
    assert np.abs(v).max() <= LIMITS.velocity * 1.001
    assert np.abs(acc).max() <= LIMITS.acceleration * 1.01
    # jerk from the published acceleration averaged over 5 ms, so that it measures the
    # profile and not the drive's ringing (a few hundred Hz); on the 1 ms grid of the stamps,
    # so that a message the probe missed leaves a gap (NaN) instead of shortening a step
    k = np.round((np.array([stamp_s(m) for m in got]) - stamp_s(got[0])) / 1e-3).astype(int)
    grid = np.full(k[-1] + 1, np.nan)
    grid[k] = acc
    jerk = np.abs(np.diff(np.convolve(grid, np.ones(5) / 5, mode="valid"))) / 1e-3
    assert np.isfinite(jerk).sum() > 100
    assert np.nanmax(jerk) <= LIMITS.jerk * 1.05
    fe = [m.data for m in probe.got("/worktable/following_error")]
    assert fe and all(math.isfinite(x) for x in fe) and max(map(abs, fe)) < 1e-4
    probe.close()
    assert proc.stop() == 0, proc.log()
    assert_replay_exact(tmp_path / "bag", tmp_path / "replayed")


def test_joint_commands_stream_is_followed_and_bad_ones_are_counted(axis, tmp_path):
    # model time at 1/20 of the wall clock, and each sample sent 10 ms of model time after the
    # last (seen on joint_states): a 100 Hz stream in model time however loaded the machine
    proc, probe = axis(domain(11), "speed_factor:=0.05", record=True)
    pub = probe.publisher(JointState, "joint_commands")
    z0 = joints(probe)[1][-1]
    speed, n = 0.02, 30
    t0 = now(probe)
    for k in range(1, n + 1):       # positions only, as topic_based_ros2_control sends them
        until(probe, proc, t0 + 0.01 * k)
        pub.publish(JointState(name=["feed_axis_joint"], position=[z0 + speed * 0.01 * k]))
    last = z0 + speed * 0.01 * n
    until(probe, proc, now(probe) + 0.3)
    t, z, v = joints(probe)
    moving = v > 0.5 * speed
    assert abs(z[-1] - last) < 1e-6
    before = rejected(probe)
    pub.publish(JointState(name=["other_joint"], position=[last]))
    pub.publish(JointState(name=["feed_axis_joint"], position=[math.nan]))
    probe.wait_for(lambda: rejected(probe) >= before + 2, "two rejections", axis=proc)
    until(probe, proc, now(probe) + 0.05)
    assert abs(joints(probe)[1][-1] - last) < 1e-6
    assert "does not name the joint" in proc.log()
    probe.close()
    assert proc.stop() == 0, proc.log()
    # the stream's speed in model time (when the node took each sample, from its bag)
    taken = taken_at(tmp_path / "bag", "/joint_commands")[:n]
    stream_speed = speed * 0.01 * (n - 1) / (taken[-1] - taken[0])
    span = t[moving][-1] - t[moving][0]
    # followed smoothly (no stop at every sample), at about the stream's speed
    assert span > 0.5 * (taken[-1] - taken[0])
    assert np.median(v[moving]) == pytest.approx(stream_speed, rel=0.25)
    assert_replay_exact(tmp_path / "bag", tmp_path / "replayed")


def test_three_point_trajectory_and_its_exact_replay(axis, tmp_path):
    proc, probe = axis(domain(12), record=True)
    z0 = joints(probe)[1][-1]
    pts = [(0.2, z0 + 0.003, 0.02), (0.4, z0 + 0.008, 0.0), (0.6, z0 + 0.002, 0.0)]
    probe.publisher(JointTrajectory, "joint_trajectory").publish(trajectory(pts))
    probe.wait_for(lambda: joints(probe)[2].max() > 0.005, "motion", axis=proc)
    until(probe, proc, now(probe) + 0.8)
    probe.close()
    assert proc.stop() == 0, proc.log()
    bag = tmp_path / "bag"
    (start,) = taken_at(bag, "/joint_trajectory")
    states = [deserialize_message(m.data, JointState)
              for m in read_messages(bag, topics=["/joint_states"])]
    t = np.array([stamp_s(m) for m in states])
    z = np.array([m.position[0] for m in states])
    for tp, p, _ in pts:        # at its time within one output period, within 5 µm
        near = np.abs(t - (start + tp)) <= 1e-3 + 1e-9
        assert near.any() and np.abs(z[near] - p).min() < 5e-6, (tp, np.abs(z[near] - p).min())
    assert_replay_exact(bag, tmp_path / "replayed")
    # a second, independent reader sees the same joint positions
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/joint_states"]
        other = [reader.deserialize(raw, c.msgtype).position[0]
                 for c, _, raw in reader.messages(connections=conns)]
    assert np.array_equal(np.array(other), z)     # the same recorded bytes, decoded twice


def test_bad_motion_input_is_refused_and_nothing_moves(axis):
    proc, probe = axis(domain(13))
    z0 = joints(probe)[1][-1]
    probe.publisher(JointTrajectory, "joint_trajectory").publish(
        trajectory([(0.3, z0 + 0.001, None), (0.2, z0 + 0.002, None)]))
    probe.publisher(PointStamped, "cmd_position").publish(point(0.99))
    probe.wait_for(lambda: rejected(probe) >= 2, "two rejections", axis=proc)
    t1 = now(probe)
    until(probe, proc, t1 + 0.1)
    _, z, v = joints(probe)
    assert np.abs(v).max() < 1e-6 and np.ptp(z) < 1e-7       # nothing moved; still publishing
    log = proc.log()
    assert "points[1].time_from_start = 0.2 s is not after points[0]" in log


def _driver_at_speed(speed: float) -> tuple[AxisDriver, Settings]:
    """An axis driver (the node's, without ROS) on the shipped settings with limits.max_speed
    = 0.5 m/s, driven by cmd_vel at ``speed`` on its own model-time clock (no wall clock)."""
    values = {**node_defaults(), "limits.max_speed": 0.5, "command_timeout": 0.0}
    settings = runtime_settings(values)
    params = load_params(overrides={"integrator.dt": 1e-4})
    session = Session(params, position=values["start_position"], output_period=1e-3,
                      limits=default_limits(params))
    driver = AxisDriver(session, settings, FRAME)
    msg = TwistStamped()
    msg.header.frame_id = FRAME
    msg.twist.linear.z = speed
    assert not driver.handover(Handover(received=[Received(CMD_VEL, msg, 0)]))
    return driver, settings


def test_d3_limit_change_that_cannot_stop_is_refused():
    """Issue 16 D3, decided on the model-time clock: at 0.5 m/s short of the travel's end,
    limits.max_acceleration := 1e-6 is refused (it could not stop inside the travel), the axis
    keeps its limits and stops at the soft limit; there, at rest, the same change is safe."""
    driver, settings = _driver_at_speed(0.5)
    slow = dataclasses.replace(settings, max_acceleration=1e-6, profile=dataclasses.replace(
        settings.profile, acceleration=1e-6))
    travel_max = driver.travel.travel_max
    while driver.session.state.feed_velocity < 0.49:
        driver.advance()
    assert driver.session.feed_position < travel_max - 0.1     # at speed, far from the end
    reason = driver.cannot_stop(slow)
    assert reason.startswith("refused:") and "to stop" in reason, reason
    highest = driver.session.feed_position
    for _ in range(3000):          # 3 s of model time: ample to reach the end and stop
        driver.advance()
        highest = max(highest, driver.session.feed_position)
    assert highest <= travel_max + 1e-6 and abs(driver.session.state.feed_velocity) < 1e-3
    assert driver.cannot_stop(slow) == ""      # at rest at the soft limit: nothing to stop


SLOW = 0.002    # m/s


def test_d3_the_node_refuses_a_limit_change_it_could_not_stop_under(axis):
    """The node's parameter service asks the driver (above): at 2 mm/s in real time the axis
    needs 2 m to stop at 1e-6 m/s² and is over 200 s of model time (>= wall time at
    speed_factor 1) from the soft limit, so the refusal does not depend on when the call is
    answered; a change it can stop under is accepted."""
    proc, probe = axis(domain(14), "speed_factor:=1.0", "command_timeout:=0.0")
    z0 = joints(probe)[1][-1]
    msg = TwistStamped()
    msg.twist.linear.z = SLOW
    probe.publisher(TwistStamped, "cmd_vel").publish(msg)
    # positions, not the joint velocity: that carries the table's vibration (~1 mm/s)
    probe.wait_for(lambda: joints(probe)[1][-1] > z0 + 0.2 * SLOW, "motion", axis=proc)

    def set_acceleration(value: float):
        req = SetParametersAtomically.Request(parameters=[Parameter(
            name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                            double_value=value))
            for name in ("limits.max_acceleration", "servo.max_acceleration")])
        return probe.answer(SetParametersAtomically, "/feed_axis/set_parameters_atomically",
                            req).result

    result = set_acceleration(1e-6)
    assert not result.successful and "to stop" in result.reason, result.reason
    assert set_acceleration(1.0).successful
    t_set = now(probe)
    until(probe, proc, t_set + 0.5)
    t, z, _ = joints(probe)
    after = t >= t_set
    speed = (z[after][-1] - z[after][0]) / (t[after][-1] - t[after][0])
    assert speed == pytest.approx(SLOW, rel=0.1)     # still moving at the commanded speed
