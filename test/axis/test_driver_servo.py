# SPDX-License-Identifier: Apache-2.0
"""The servo drive (drive.model = servo, the node's default) through the axis driver
in-process, on the model's clock (axis_run.py), as test/ros/test_node_drive.py checked it on a
node in a subprocess: a positions-only joint_trajectory followed with the position loop's lag,
the motor joint turning with the screw, and joint_commands effort as a torque command, one
beyond drive.torque_limit refused and counted; and, as test/ros/test_node_servo_state.py saw it
in servo/state and /diagnostics, a move that asks more than the torque limit saturates the
velocity loop and the report says so."""

from __future__ import annotations

import numpy as np
import pytest
from axis_run import JOINT, MOTOR_JOINT, AxisRun, joint_state, point, trajectory, twist

from ballscrew_ros.axis import outputs
from ballscrew_ros.axis.driver import JOINT_COMMANDS, JOINT_TRAJECTORY
from ballscrew_ros.model.build import build_model
from ballscrew_ros.node_settings import node_defaults
from ballscrew_ros.ros.report import WARN
from ballscrew_ros.session import TORQUE

KV = 20.0


def test_servo_follows_a_trajectory_with_the_position_loops_lag():
    run = AxisRun(command_timeout=0.0, servo__kv=KV)
    run.run(0.01)
    assert (run.frames.joint, run.frames.motor_joint) == ("feed_axis_joint", MOTOR_JOINT)
    z0 = run.joints()[1][-1]
    first = len(run.samples)
    assert not run.send((JOINT_TRAJECTORY, trajectory([(1.0, z0 + 0.01, None)])))
    run.run(1.3)  # the move and 0.3 s of settling
    s = run.samples
    _, z, velocity, _ = run.joints()
    motor = np.array([outputs.motor_joint_values(s, i) for i in range(len(s))])
    errors = s.following_error()[first:]
    # the motor joint beside the prismatic one: 10 mm of travel is 10/16 of a turn
    turned = motor[-1, 0] - motor[first, 0]
    assert turned == pytest.approx(2 * np.pi * 0.01 / 0.016, rel=0.01)
    assert np.abs(motor[:, 2]).max() > 0.5  # the motor torque, N·m
    # 10 mm in 1 s: the position loop lags v/Kv = 0.5 mm while the feed is steady
    assert 0.8 * 0.01 / KV < errors.max() < 1.5 * 0.01 / KV
    assert velocity[first:].min() > -1e-4  # never against the move's direction
    assert z[-1] == pytest.approx(z0 + 0.01, abs=2e-6)  # settled on the end


def test_torque_commands_through_joint_commands_effort():
    """joint_commands with an effort for the motor joint is a torque command (ros2_control's
    effort interface): on a frictionless axis the table accelerates at p T / J_total; a torque
    beyond drive.torque_limit is refused, counted and changes nothing."""
    frictionless = {
        f"model.drive.{k}": 0.0
        for k in (
            "friction_preload_scale",
            "friction_rolling",
            "friction_viscous",
            "friction_coulomb",
        )
    }
    run = AxisRun(**frictionless)
    run.run(0.01)
    (r,) = run.send((JOINT_COMMANDS, joint_state([MOTOR_JOINT], effort=[1000.0])))
    assert r.reason == "effort[0] = 1000 N·m exceeds drive.torque_limit = 30 N·m"
    assert run.diagnostics()["rejected_messages"] == "1"
    assert run.driver.motion.mode != TORQUE
    run.run(0.01)
    torque = 1.0
    start = run.session.t
    assert not run.send((JOINT_COMMANDS, joint_state([MOTOR_JOINT], effort=[torque])))
    assert run.driver.motion.mode == TORQUE
    run.run(0.1)
    t, _, v, _ = run.joints()
    window = (t > start + 0.02) & (t < start + 0.07)
    drive = build_model(run.params).drive
    expected = drive.lead_per_rad * torque / drive.total_inertia(run.params.geometry.table_mass)
    assert np.polyfit(t[window], v[window], 1)[0] == pytest.approx(expected, rel=0.02)


def test_a_move_beyond_the_torque_limit_saturates_and_the_report_warns():
    """10 mm in 0.1 s against a 3 N·m torque limit: at the start of the move the velocity loop
    asks more than the limit (its proportional part alone: K_p |e_ω| > T_max), the torque stays
    within it and reaches it; settled afterwards. The report counts the saturated periods and
    warns for the window, naming the share and T_max (what /diagnostics says)."""
    limit = 3.0
    run = AxisRun(command_timeout=0.0, **{"model.drive.torque_limit": limit})
    run.run(0.01)
    z0 = run.joints()[1][-1]
    assert not run.send((JOINT_TRAJECTORY, trajectory([(0.1, z0 + 0.01, None)])))
    run.run(0.5)
    s = run.samples
    rows = np.array(
        [outputs.servo_state_values(s, i, run.frames.torque_constant) for i in range(len(s))]
    )
    torque, _, velocity_error, saturated, _ = rows.T
    assert set(np.unique(saturated)) == {0.0, 1.0}
    assert np.abs(torque).max() <= limit + 1e-9
    assert np.abs(torque).max() > 0.9 * limit
    assert np.abs(velocity_error).max() > limit / node_defaults()["servo.velocity_gain"]
    assert abs(velocity_error[-1]) < 0.1 and saturated[-1] == 0.0
    assert run.joints()[1][-1] == pytest.approx(z0 + 0.01, abs=2e-6)  # it got there
    assert run.report.torque_saturated_periods == int(saturated.sum())
    level, message, values = run.status()
    share = 100.0 * saturated.sum() / len(saturated)
    assert level == WARN
    assert message == f"torque limit reached in {share:.1f} % of the last window: T_max = 3 N·m"
    assert values["torque_saturated_window_pct"] == f"{share:.1f}"


#: the feed of the moves the loop changes below [m/s] (3 m/min)
FEED = 0.05


def _stream(run: AxisRun, start: float, seconds: float) -> None:
    """A 100 Hz joint_commands position stream going on at FEED from ``start`` for ``seconds``."""
    for k in range(round(seconds / 0.01)):
        assert not run.send(
            (JOINT_COMMANDS, joint_state([JOINT], position=[start + FEED * k * 0.01]))
        )
        run.run(0.01)


@pytest.mark.parametrize(
    "first, then",
    [
        ("cmd_vel", "cmd_position"),
        ("cmd_vel", "joint_trajectory"),
        ("cmd_position", "joint_trajectory"),
        ("joint_trajectory", "cmd_position"),
        ("joint_trajectory", "joint_commands"),
    ],
)
def test_a_command_of_another_kind_mid_move_changes_loops_without_a_jump(first, then):
    """Bumpless transfer: a move at FEED taken over mid-way by a command of another kind that
    goes on the same way. Between position-loop commands the set-point goes on from where it
    was (the following error kept); from the velocity loop it starts ahead of the feedback by
    the error the position loop needs at that speed, v/K_v. Either way the table never backs
    up and its acceleration stays within the axis' limits; a set-point taken from the feedback
    instead dropped the loop's speed demand to 0, braked the table at the torque limit
    (~43 m/s²) and moved it back before it caught up."""
    run = AxisRun(command_timeout=0.0, servo__kv=KV)
    run.run(0.01)

    def move(kind: str, distance: float, seconds: float) -> None:
        """``distance`` on from the set-point now (a trajectory in ``seconds``)."""
        end = run.samples.setpoint[-1] + distance
        message = {
            "cmd_vel": lambda: twist(FEED),
            "cmd_position": lambda: point(end),
            "joint_trajectory": lambda: trajectory([(seconds, end, None)]),
        }[kind]()
        assert not run.send((kind, message))

    move(first, 0.05, 1.0)
    run.run(0.3)
    switch = len(run.samples)
    error_before = run.samples.following_error()[-1]
    if then == "joint_commands":
        _stream(run, run.samples.setpoint[-1], 0.3)
    else:
        move(then, 0.03, 0.6)
    run.run(0.6)
    t, _, v, _ = run.joints()
    after = slice(switch - 1, None)
    assert v[after].min() > -1e-4  # never against the move
    acceleration = np.diff(v[after]) / np.diff(t[after])
    assert np.abs(acceleration).max() < node_defaults()["limits.max_acceleration"]
    # the following error goes on: kept, or from the velocity loop the position loop's v/K_v
    error_after = run.samples.following_error()[switch]
    expected = FEED / KV if first == "cmd_vel" else error_before
    assert error_after == pytest.approx(expected, rel=0.1)
