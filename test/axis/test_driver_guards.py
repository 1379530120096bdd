# SPDX-License-Identifier: Apache-2.0
"""The axis' guards and run-time settings through the driver in-process, on the model's clock
(axis_run.py): the command timeout, the soft travel limit, a held force, the rejection of bad
commands with their reasons and counts in what /diagnostics is made from, and an excitation
set at run time, as test/ros/test_node_axis.py checked them on a node in a subprocess over
DDS; the same criteria or tighter, with no scheduler between a command and the boundary that
takes it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from axis_run import AxisRun, twist, wrench

from ballscrew_ros.axis.driver import CMD_FORCE, CMD_VEL
from ballscrew_ros.operating_point import Load
from ballscrew_ros.session import AxisCommand, Session


def test_command_timeout_ramps_to_zero_and_holds():
    """The servo drive (the node's default) at command_timeout 0.05 s: one cmd_vel and no
    fresh one; the axis moves for no longer than the timeout, ramps to 0 and holds, and the
    report says it is limited by the timeout, once."""
    run = AxisRun(command_timeout=0.05)
    run.run(0.001)
    sent = run.t
    assert not run.send((CMD_VEL, twist(0.02)))
    run.run(0.5)
    t, z, vel, _ = run.joints()
    assert vel.max() >= 0.019
    moving = t[vel > 0.01]
    assert moving[-1] - moving[0] < 0.05 + 0.01  # moved for at most the timeout
    # the servo's position loop settles the table on the stopped set-point with 1/Kv = 33 ms:
    # 0.35 s after the stop it moves by nm
    tail = t >= t[-1] - 0.05
    assert np.abs(vel[tail]).max() < 1e-3  # and holds
    assert np.ptp(z[tail]) < 1e-6
    assert run.diagnostics()["limited_now"] == "timeout"
    timeouts = [at for at, name in run.new_limits if name == "timeout"]
    assert len(timeouts) == 1 and sent + 0.05 <= timeouts[0] <= sent + 0.05 + 0.002, run.new_limits


def test_a_fresh_command_within_the_timeout_keeps_the_axis_moving():
    """The other side of the timeout: cmd_vel every 40 ms (< 0.05 s) keeps the feed at speed,
    nothing limited."""
    run = AxisRun(command_timeout=0.05)
    for _ in range(10):
        assert not run.send((CMD_VEL, twist(0.02)))
        run.run(0.04)
    _, _, vel, _ = run.joints()
    assert vel[-100:].min() > 0.019
    assert run.diagnostics()["limited_now"] == "none"
    assert not run.new_limits


def test_an_idle_axis_with_a_timeout_is_not_limited():
    """An axis that was never sent a cmd_vel is at rest, not timed out: nothing limited, no
    limit hit, the report OK (test/ros/test_node_ros_user.py saw this over DDS too)."""
    run = AxisRun(command_timeout=0.05)
    run.run(0.5)
    level, message, values = run.status()
    assert (level, message) == (0, "running")
    assert values["limited_now"] == "none" and not run.new_limits
    assert np.abs(run.joints()[2]).max() < 1e-9


def test_a_reset_brings_the_moving_axis_back_to_its_start_and_time_goes_on():
    run = AxisRun(command_timeout=0.0)
    run.run(0.001)
    z_start = run.joints()[1][0]
    assert not run.send((CMD_VEL, twist(0.05)))
    run.run(0.1)
    assert run.joints()[1][-1] > z_start + 1e-3
    run.send(reset=True)
    run.run(0.02)
    _, z, vel, _ = run.joints()
    assert abs(z[-1] - z_start) < 1e-7 and abs(vel[-1]) < 1e-6
    assert np.all(np.diff(run.stamps_ns) == 1_000_000)  # model time goes on across it


def test_soft_travel_limit_stops_the_axis():
    """0.2 m/s towards the far limit: the kinematic axis stops at travel_max (the servo's
    stopping distance includes the period it decides for, so it does not overshoot), and the
    report counts one travel limit hit."""
    run = AxisRun(
        **{"model.drive.model": "kinematic", "command_timeout": 0.0, "start_position": 0.93}
    )
    travel_max = run.session.limits.travel_max
    assert travel_max > 0.93
    assert not run.send((CMD_VEL, twist(0.2)))
    run.run(0.6)
    _, z, vel, _ = run.joints()
    assert vel.max() > 0.19
    assert travel_max - 2e-3 < z[-1] < travel_max + 1e-6  # + z_w (µm)
    assert z.max() < travel_max + 1e-6  # never past it
    assert abs(vel[-1]) < 1e-3
    d = run.diagnostics()
    assert d["limit_hits_travel"] == "1" and d["limit_hits_speed"] == "0"


def test_force_moves_worktable_by_static_amount():
    """A held 5000 N axial force on the kinematic axis: 0.3 s after it is applied (the ζ = 0.05
    ringing has decayed) the table sits where the static model puts it, within 1 % + 20 nm."""
    run = AxisRun(**{"model.drive.model": "kinematic"})
    run.run(0.05)
    z_before = run.joints()[1][-10:].mean()
    assert not run.send((CMD_FORCE, wrench(5000.0)))
    run.run(0.35)
    t, z, _, effort = run.joints()
    assert abs(effort[-1] - effort[49]) > 1000  # the force in joint_states' effort
    z_after = z[t >= t[-1] - 0.03].mean()
    static = (
        Session(run.params, command=AxisCommand(load=Load.axial(5000.0))).state.q[2]
        - Session(run.params).state.q[2]
    )
    assert abs(static) > 1e-6
    assert abs((z_after - z_before) - static) < 0.01 * abs(static) + 2e-8


def test_bad_messages_are_rejected_with_their_reasons_and_counted():
    """Each bad cmd_vel / cmd_force is refused naming its field, counted in the report's
    rejected_messages and last_rejection, applies nothing; a good one after them applies."""
    run = AxisRun(command_timeout=0.0)
    run.run(0.01)
    rejected = run.send(
        (CMD_VEL, twist(math.nan)),
        (CMD_VEL, twist(0.01, frame="map")),
        (CMD_VEL, twist(0.01, stamp_s=5.0)),  # 5 s from now (command_max_age 1 s)
        (CMD_VEL, twist(5.0)),  # past limits.max_speed
        (CMD_FORCE, wrench(1e6)),  # past limits.max_force
        (CMD_FORCE, wrench(0.0, torque_x=math.inf)),
    )
    reasons = [r.reason for r in rejected]
    assert len(reasons) == 6, reasons
    assert reasons[0] == "twist.linear.z = nan is not finite"
    assert reasons[1] == "header.frame_id = 'map', expected 'feed_axis_base' (or empty)"
    assert reasons[2].startswith("header.stamp = 5.000000 s is outside -0.990000–1.010000 s"), (
        reasons[2]
    )
    assert reasons[3] == "twist.linear.z = 5 m/s exceeds limits.max_speed = 0.5 m/s"
    assert reasons[4] == "wrench.force.z = 1e+06 N exceeds limits.max_force = 20000 N"
    assert reasons[5] == "wrench.torque.x = inf is not finite"
    d = run.diagnostics()
    assert d["rejected_messages"] == "6" and d["last_rejection"] == reasons[5]
    run.run(0.05)
    _, z, vel, effort = run.joints()
    assert np.abs(vel).max() < 1e-4 and abs(effort[-1]) < 1e3  # nothing applied
    assert not run.send((CMD_VEL, twist(0.01)))  # a good one after the bad ones applies
    run.run(0.2)
    _, z, vel, _ = run.joints()
    assert vel.max() >= 0.0099 and np.all(np.isfinite(z))
    assert run.diagnostics()["rejected_messages"] == "6"


@pytest.mark.parametrize("v", [math.inf, -math.inf])
def test_an_infinite_velocity_is_refused(v):
    run = AxisRun(command_timeout=0.0)
    (r,) = run.send((CMD_VEL, twist(v)))
    assert r.reason == f"twist.linear.z = {v!r} is not finite"


def test_an_excitation_set_at_run_time_shakes_the_table_at_its_frequency():
    """excitation.amplitude := [0, 0, 30] N at excitation.frequency := 200 Hz, handed over as
    the node hands over a parameter change: the table at rest before, then its acceleration
    at 200 Hz (a least-squares sine fit leaves < 1 % of it), at an amplitude of the order of
    30 N on the 58 kg table (0.52 m/s² rigid; seen 0.18 m/s² through the servo's stiffness)."""
    run = AxisRun(command_timeout=0.0)
    run.run(0.2)
    assert np.abs(run.accel()).max() < 1e-9
    settings = run.settings(excitation__amplitude=[0.0, 0.0, 30.0], excitation__frequency=200.0)
    assert not run.send(settings=settings)
    assert run.driver.settings == settings
    run.run(0.5)
    t, a = run.samples.t, run.accel()
    late = t > t[-1] - 0.2  # the start's transient decayed
    x = a[late] - a[late].mean()
    basis = np.c_[np.sin(2 * np.pi * 200.0 * t[late]), np.cos(2 * np.pi * 200.0 * t[late])]
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    assert np.std(x - basis @ coef) < 0.01 * np.std(x)
    assert 0.1 < np.hypot(*coef) < 30.0 / run.params.geometry.table_mass
