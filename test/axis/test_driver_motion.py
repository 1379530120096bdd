# SPDX-License-Identifier: Apache-2.0
"""Motion commands through the axis driver in-process, on the model's clock (axis_run.py): what
test/ros/test_node_axis.py and test_node_motion.py checked on a node in a subprocess over DDS
(cmd_vel, cmd_position, joint_commands, joint_trajectory, the acceleration limit, refused motion
input), with the same criteria or tighter: every period is seen, and each command is taken at a
known boundary instead of when a loaded scheduler delivered it.

The kinematic axis (drive.model = kinematic: the planned motion imposed), as those node tests
ran it, so the planned motion and the profile's limits are checked to the µm."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from axis_run import AxisRun, joint_state, point, trajectory, twist

from ballscrew_ros.axis.driver import (
    CMD_POSITION,
    CMD_VEL,
    JOINT_COMMANDS,
    JOINT_TRAJECTORY,
    AxisDriver,
    Handover,
    Received,
)
from ballscrew_ros.axis.settings import Settings, runtime_settings
from ballscrew_ros.node_settings import default_profile, node_defaults
from ballscrew_ros.params import load_params
from ballscrew_ros.session import POSITION, TRAJECTORY, Session, default_limits

LIMITS = default_profile()  # the node's defaults: servo.max_velocity, _acceleration, _jerk


def kinematic(**values) -> AxisRun:
    """The node tests' kinematic axis: no command timeout, one period to settle."""
    run = AxisRun(**{"model.drive.model": "kinematic", "command_timeout": 0.0, **values})
    run.run(0.001)
    return run


def test_velocity_command_integrates_to_position():
    """After the ramp, the table advances v·Δt: the dynamic displacement z_w changes by less
    than 5 µm over 0.1 s (the inertial load of the ramp is ~1 µm), so |Δz − vΔt| < 5 µm."""
    run = kinematic()
    v = 0.05
    assert not run.send((CMD_VEL, twist(v)))
    run.run(0.2)
    t, z, vel, _ = run.joints()
    assert vel.max() >= 0.999 * v
    t_reached = t[np.argmax(vel >= 0.999 * v)]
    assert t_reached < 0.1  # the ramp at limits.max_acceleration
    i1 = np.searchsorted(t, t_reached + 0.01)
    i2 = np.searchsorted(t, t_reached + 0.11)
    assert abs((z[i2] - z[i1]) - v * (t[i2] - t[i1])) < 5e-6


def test_acceleration_limit():
    """0 → 0.1 m/s at limits.max_acceleration = 2 m/s²: every 5 ms slope of the table's velocity
    stays within 10 % of the limit (dynamic velocity ~1 mm/s), and the ramp reaches it."""
    run = kinematic(limits__max_acceleration=2.0)
    assert not run.send((CMD_VEL, twist(0.1)))
    run.run(0.1)
    t, _, vel, _ = run.joints()
    assert vel.max() >= 0.0999
    step = 5  # periods: 5 ms, every period seen
    slope = (vel[step:] - vel[:-step]) / (t[step:] - t[:-step])
    assert slope.max() <= 2.0 * 1.1
    inside = (vel[:-step] > 0.005) & (vel[step:] < 0.095)  # both ends on the ramp
    assert inside.sum() > 30  # the 50 ms ramp, off its corners
    assert slope[inside].min() >= 2.0 * 0.9  # every slope on the ramp at the limit


def test_position_step_ends_on_target_within_the_limits():
    run = kinematic()
    z0 = run.joints()[1][-1]
    assert not run.send((CMD_POSITION, point(z0 + 0.010)))
    assert run.driver.motion.mode == POSITION
    run.run(0.5)
    _, z, v, _ = run.joints()
    assert abs(z[-1] - (z0 + 0.010)) < 1e-6
    # published velocity (feed + dynamic) and acceleration within the limits; the dynamic part
    # of the published values is the drive's vibration, a few parts in a thousand here
    acc = run.accel()
    assert np.abs(v).max() <= LIMITS.velocity * 1.001
    assert np.abs(acc).max() <= LIMITS.acceleration * 1.01
    # jerk from the acceleration averaged over 5 ms, so that it measures the profile and not
    # the drive's ringing (a few hundred Hz)
    jerk = np.abs(np.diff(np.convolve(acc, np.ones(5) / 5, mode="valid"))) / 1e-3
    assert np.max(jerk) <= LIMITS.jerk * 1.05
    assert np.max(jerk) >= LIMITS.jerk * 0.5  # the profile is jerk-limited, not a step
    fe = run.samples.following_error()
    assert np.all(np.isfinite(fe)) and np.abs(fe).max() < 1e-4


def test_joint_commands_stream_is_followed_and_bad_ones_are_refused():
    """A positions-only 100 Hz joint_commands stream (as topic_based_ros2_control sends it) is
    followed smoothly at the stream's speed and ends on its last sample; a joint_commands that
    names another joint or gives NaN is refused, naming why, and nothing moves."""
    run = kinematic()
    z0 = run.joints()[1][-1]
    speed, n = 0.02, 30
    t0 = run.t
    for k in range(1, n + 1):
        run.run(0.01)
        assert not run.send(
            (JOINT_COMMANDS, joint_state(["feed_axis_joint"], position=[z0 + speed * 0.01 * k]))
        )
    last = z0 + speed * 0.01 * n
    run.run(0.3)
    t, z, v, _ = run.joints()
    assert abs(z[-1] - last) < 1e-6
    moving = v > 0.5 * speed
    # followed smoothly (no stop at every sample), at the stream's speed
    assert t[moving][-1] - t[moving][0] > 0.8 * 0.01 * (n - 1)
    assert np.median(v[moving]) == pytest.approx(speed, rel=0.05)
    assert t[moving][0] > t0  # not before the first sample
    rejected = run.send(
        (JOINT_COMMANDS, joint_state(["other_joint"], position=[last])),
        (JOINT_COMMANDS, joint_state(["feed_axis_joint"], position=[math.nan])),
    )
    assert [r.reason for r in rejected] == [
        "name = ['other_joint'] does not name the joint 'feed_axis_joint'",
        "position[0] = nan is not finite",
    ]
    assert run.diagnostics()["rejected_messages"] == "2"
    run.run(0.05)
    assert abs(run.joints()[1][-1] - last) < 1e-6


def test_three_point_trajectory_passes_its_points_at_their_times():
    run = kinematic()
    z0 = run.joints()[1][-1]
    pts = [(0.2, z0 + 0.003, 0.02), (0.4, z0 + 0.008, 0.0), (0.6, z0 + 0.002, 0.0)]
    start = run.session.t
    assert not run.send((JOINT_TRAJECTORY, trajectory(pts)))
    assert run.driver.motion.mode == TRAJECTORY
    run.run(0.8)
    t, z, _, _ = run.joints()
    for tp, p, _ in pts:  # at its time within one output period, within 5 µm
        near = np.abs(t - (start + tp)) <= 1e-3 + 1e-9
        assert near.any() and np.abs(z[near] - p).min() < 5e-6, (tp, np.abs(z[near] - p).min())
    assert abs(z[-1] - pts[-1][1]) < 1e-6  # and rests on the last one


@pytest.mark.parametrize("drive", ["kinematic", "servo"])
@pytest.mark.parametrize("ahead", [0.25, -0.5])
def test_a_trajectory_starts_at_its_stamp_when_that_is_ahead(drive, ahead):
    """As the JointTrajectoryController: a trajectory stamped later than when the node takes
    it starts at its stamp (the axis holds until then: its first point is where the axis is);
    one stamped in the past (within command_max_age) starts when taken, as a zero stamp
    does (before, every stamp started it when taken)."""
    run = AxisRun(**{"model.drive.model": drive, "command_timeout": 0.0})
    run.run(0.05)
    z0 = run.joints()[1][-1]
    taken = run.t
    start = taken + max(ahead, 0.0)
    pts = [(0.0, z0, None), (0.2, z0 + 0.003, None), (0.4, z0 + 0.003, None)]
    assert not run.send((JOINT_TRAJECTORY, trajectory(pts, stamp_s=taken + ahead)))
    run.run(1.0)
    t, z, _, _ = run.joints()
    # held until its start (the kinematic axis' ruckig looks 10 ms ahead: from 20 ms before)
    before = (t >= taken) & (t <= start - 0.02)
    assert ahead < 0 or np.abs(z[before] - z0).max() < 1e-6
    # linear from the first point to the second: halfway at 0.1 s, within the following
    # of the servo (a 1.5 mm/s ramp, 1/Kv = 33 ms behind: 50 µm) or the kinematic profile's
    # ruckig (10 µm)
    half = np.argmin(np.abs(t - (start + 0.1 + (0.033 if drive == "servo" else 0.0))))
    assert abs(z[half] - (z0 + 0.0015)) < 2e-5, (t[half], z[half] - z0)
    assert abs(z[-1] - (z0 + 0.003)) < 2e-6


def test_bad_motion_input_is_refused_and_nothing_moves():
    run = kinematic()
    z0 = run.joints()[1][-1]
    rejected = run.send(
        (JOINT_TRAJECTORY, trajectory([(0.3, z0 + 0.001, None), (0.2, z0 + 0.002, None)])),
        (CMD_POSITION, point(0.99)),
    )
    assert len(rejected) == 2
    assert rejected[0].reason.startswith(
        "points[1].time_from_start = 0.2 s is not after points[0]"
    ), rejected[0].reason
    assert re.match(
        r"point\.z = 0\.99 m is outside the soft travel limits \[0\.\d+, 0\.\d+\] m",
        rejected[1].reason,
    ), rejected[1].reason
    assert run.diagnostics()["rejected_messages"] == "2"
    before = len(run.samples)
    run.run(0.1)
    _, z, v, _ = run.joints()
    assert np.abs(v[before:]).max() < 1e-6 and np.ptp(z[before:]) < 1e-7  # nothing moved


def _driver_at_speed(speed: float) -> tuple[AxisDriver, Settings]:
    """An axis driver (the node's, without ROS) on the shipped settings with limits.max_speed
    = 0.5 m/s, driven by cmd_vel at ``speed`` on its own model-time clock (no wall clock)."""
    values = {**node_defaults(), "limits.max_speed": 0.5, "command_timeout": 0.0}
    settings = runtime_settings(values)
    params = load_params(overrides={"integrator.dt": 1e-4})
    session = Session(
        params, position=values["start_position"], output_period=1e-3, limits=default_limits(params)
    )
    driver = AxisDriver(session, settings, "feed_axis_base")
    assert not driver.handover(Handover(received=[Received(CMD_VEL, twist(speed), 0)]))
    return driver, settings


def test_d3_limit_change_that_cannot_stop_is_refused():
    """Issue 16 D3, decided on the model-time clock: at 0.5 m/s short of the travel's end,
    limits.max_acceleration := 1e-6 is refused (it could not stop inside the travel), the axis
    keeps its limits and stops at the soft limit; there, at rest, the same change is safe."""
    driver, settings = _driver_at_speed(0.5)
    slow = dataclasses.replace(
        settings,
        max_acceleration=1e-6,
        profile=dataclasses.replace(settings.profile, acceleration=1e-6),
    )
    travel_max = driver.travel.travel_max
    while driver.session.state.feed_velocity < 0.49:
        driver.advance()
    assert driver.session.feed_position < travel_max - 0.1  # at speed, far from the end
    reason = driver.cannot_stop(slow)
    assert reason.startswith("refused:") and "to stop" in reason, reason
    highest = driver.session.feed_position
    for _ in range(3000):  # 3 s of model time: ample to reach the end and stop
        driver.advance()
        highest = max(highest, driver.session.feed_position)
    assert highest <= travel_max + 1e-6 and abs(driver.session.state.feed_velocity) < 1e-3
    assert driver.cannot_stop(slow) == ""  # at rest at the soft limit: nothing to stop
