# SPDX-License-Identifier: Apache-2.0
"""Servo mode's joint_commands position stream through the driver on a synthetic clock (no
executor, no DDS, as ros2_controllers test a controller with update(time, period)): a 100 Hz
ramp with 10–40 ms random gaps, as topic_based_ros2_control's TopicBasedSystem sends it, is
followed without moving back, with a steady lag that the following error shows; kinematic mode
keeps today's stream handling. A positions-only joint_trajectory in servo mode never backs up and
overshoots no more than the servo does on a jerk-limited move."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ballscrew_ros.axis.driver import (
    CMD_POSITION,
    JOINT_COMMANDS,
    JOINT_TRAJECTORY,
    AxisDriver,
    Handover,
    Received,
)
from ballscrew_ros.axis.settings import runtime_settings
from ballscrew_ros.node_settings import node_defaults
from ballscrew_ros.params import load_params
from ballscrew_ros.session import POSITION, STREAM, Session

DEFAULTS = node_defaults()
FEED = 0.02  # m/s (1.2 m/min)


def drive(
    servo: bool, seconds: float = 1.5
) -> tuple[AxisDriver, np.ndarray, np.ndarray, np.ndarray]:
    """The ramp stream, one period at a time; (driver, joint position, velocity, following
    error) per period."""
    overrides = {"integrator.dt": 5e-5, **({"drive.model": "servo"} if servo else {})}
    session = Session(load_params(overrides=overrides), output_period=1e-3, backend="fast")
    d = AxisDriver(session, runtime_settings(DEFAULTS), "base")
    rng = np.random.default_rng(20)
    next_sample = 0.0
    z0 = session.joint_position
    pos, vel, fe = [], [], []
    for _ in range(round(seconds / 1e-3)):
        t = session.t
        received = []
        if t >= next_sample - 1e-12:
            received.append(
                Received(
                    JOINT_COMMANDS,
                    JointState(name=["feed_axis_joint"], position=[z0 + FEED * t]),
                    0,
                )
            )
            next_sample = t + rng.uniform(0.010, 0.040)
        assert not d.handover(Handover(received=received))
        out, _ = d.advance()
        pos.append(out.nut_position[0] + out.q[0, 2])
        vel.append(out.feed_velocity[0] + out.v[0, 2])
        fe.append(out.following_error()[0])
    return d, np.array(pos), np.array(vel), np.array(fe)


def test_servo_stream_with_random_gaps_never_moves_back_and_lags_steadily():
    d, pos, vel, fe = drive(servo=True)
    assert d.session.command.mode == STREAM
    assert vel.min() > -1e-4  # no reversal the commands did not ask
    travelled = pos[-1] - pos[0]
    assert travelled > 0.8 * FEED * 1.5
    # the commanded ramp minus the table, steady over the last half second: one stream
    # interval (about 25 ms) plus the position loop's v/Kv behind, within one longest gap
    z0 = pos[0]
    lag = z0 + FEED * np.arange(1, pos.size + 1) * 1e-3 - pos
    steady = lag[-500:]
    assert 0.02 * FEED < steady.mean() < 0.10 * FEED
    assert steady.max() - steady.min() < 0.04 * FEED
    assert fe[-500:].mean() > 0.5 * FEED / DEFAULTS["servo.kv"]  # the loop's lag shows


def test_kinematic_mode_keeps_todays_stream_handling():
    d, *_ = drive(servo=False, seconds=0.3)
    assert d.session.command.mode == POSITION


def move(message: Received, seconds: float = 2.0) -> tuple[float, np.ndarray, np.ndarray]:
    """Servo mode: one motion command through the driver; (start, joint position, velocity)."""
    session = Session(
        load_params(overrides={"integrator.dt": 5e-5, "drive.model": "servo"}),
        output_period=1e-3,
        backend="fast",
    )
    d = AxisDriver(session, runtime_settings(DEFAULTS), "base")
    z0 = session.joint_position
    assert not d.handover(Handover(received=[message]))
    pos, vel = [], []
    for _ in range(round(seconds / 1e-3)):
        out, _ = d.advance()
        pos.append(out.nut_position[0] + out.q[0, 2])
        vel.append(out.feed_velocity[0] + out.v[0, 2])
    return z0, np.array(pos), np.array(vel)


@pytest.mark.parametrize("distance, seconds", [(0.05, 1.0), (-0.1, 0.5), (0.2, 1.0)])
def test_positions_only_trajectory_never_backs_up_nor_overshoots_past_the_servo(distance, seconds):
    """A positions-only joint_trajectory (a linear spline: velocity steps at both ends, 0.2 m/s
    in the last case) never moves against its direction and overshoots its end by no more than
    the servo's own overshoot: that of a jerk-limited cmd_position move to the same end (1.3 µm
    with the defaults; ruckig aiming ahead at the velocity steps backed up 2.6 mm and overshot
    6.7 mm here)."""
    z0 = Session(load_params(overrides={"drive.model": "servo"})).joint_position
    end = z0 + distance
    sign = math.copysign(1.0, distance)
    msg = JointTrajectory(
        joint_names=["feed_axis_joint"],
        points=[
            JointTrajectoryPoint(
                positions=[end],
                time_from_start=Duration(sec=int(seconds), nanosec=round(seconds % 1 * 1e9)),
            )
        ],
    )
    _, pos, vel = move(Received(JOINT_TRAJECTORY, msg, 0))
    point = PointStamped()
    point.header.frame_id = "base"
    point.point.z = end
    _, own, _ = move(Received(CMD_POSITION, point, 0))
    servo_overshoot = float(np.max(sign * (own - end)))
    assert 0.0 < servo_overshoot < 1e-5
    assert float(np.min(sign * vel)) > -1e-4  # never against the direction
    assert float(np.max(sign * (z0 - pos))) < 1e-6  # never behind its start
    assert float(np.max(sign * (pos - end))) <= servo_overshoot * 1.05 + 1e-8
    assert pos[-1] == pytest.approx(end, abs=1e-6)
