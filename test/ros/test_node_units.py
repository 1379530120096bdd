# SPDX-License-Identifier: Apache-2.0
"""The node's pure parts without a ROS graph: command checks, settings validation, the driver's
hand-over order, message conversion."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist, TwistStamped, WrenchStamped

from ballscrew_ros.axis import commands, outputs
from ballscrew_ros.axis.driver import CMD_FORCE, CMD_VEL, AxisDriver, Handover, Received
from ballscrew_ros.axis.settings import RUNTIME, runtime_settings, settings_values, structure
from ballscrew_ros.node_settings import default_cascade, node_defaults
from ballscrew_ros.params import load_params
from ballscrew_ros.recording import settings_from_message
from ballscrew_ros.ros import convert
from ballscrew_ros.ros.parameters import check_overrides
from ballscrew_ros.ros.recorder import ALREADY, STARTED, recording_path, settings_message
from ballscrew_ros.session import AxisCommand, Session

DEFAULTS = node_defaults()


def test_velocity_checks_name_the_field():
    ok = TwistStamped()
    ok.twist.linear.z = 0.1
    assert commands.velocity_command(ok, "base", 0.0, 1.0, 0.5) == 0.1
    bad = TwistStamped()
    bad.twist.angular.y = math.inf
    with pytest.raises(commands.CommandRejected, match=r"twist\.angular\.y"):
        commands.velocity_command(bad, "base", 0.0, 1.0, 0.5)
    fast = Twist()
    fast.linear.z = -0.6
    with pytest.raises(commands.CommandRejected, match=r"^linear\.z = -0.6 m/s exceeds"):
        commands.velocity_command(fast, "base", 0.0, 1.0, 0.5)
    framed = TwistStamped()
    framed.header.frame_id = "map"
    with pytest.raises(commands.CommandRejected, match="header.frame_id"):
        commands.velocity_command(framed, "base", 0.0, 1.0, 0.5)
    old = TwistStamped()
    old.header.stamp = Time(sec=100)
    with pytest.raises(commands.CommandRejected, match="header.stamp"):
        commands.velocity_command(old, "base", 200.0, 1.0, 0.5)
    assert commands.velocity_command(old, "base", 200.0, 0.0, 0.5) == 0.0  # age check off


def test_force_checks():
    w = WrenchStamped()
    w.wrench.force.y = -3.0e4
    with pytest.raises(commands.CommandRejected, match=r"wrench\.force\.y .* limits\.max_force"):
        commands.force_command(w, "", 0.0, 0.0, 2.0e4)
    w.wrench.force.y = -1.0e4
    assert commands.force_command(w, "", 0.0, 0.0, 2.0e4) == (0.0, -1.0e4, 0.0)


def test_settings_validation_and_round_trip():
    s = runtime_settings(DEFAULTS)
    assert settings_from_message(settings_message(s)) == s
    assert set(settings_values(s)) == set(RUNTIME)
    with pytest.raises(ValueError, match=r"excitation\.amplitude\[y\] = 30000 N exceeds"):
        runtime_settings({**DEFAULTS, "excitation.amplitude": [0.0, 3e4, 0.0]})
    with pytest.raises(ValueError, match=r"imu\.gravity: expected 3 numbers"):
        runtime_settings({**DEFAULTS, "imu.gravity": [9.8]})
    with pytest.raises(ValueError, match="pose_rate = 300 Hz must divide"):
        structure({**DEFAULTS, "pose_rate": 300})
    # the schema's checker: parameter, value and range (a replay or a bag's settings meet it too)
    with pytest.raises(
        ValueError,
        match=r"^limits\.max_speed = 50 m/s is out of range "
        r"\[1e-06, 10\] m/s$",
    ):
        runtime_settings({**DEFAULTS, "limits.max_speed": 50.0})
    with pytest.raises(ValueError, match=r"^speed_factor: nan is not finite$"):
        runtime_settings({**DEFAULTS, "speed_factor": math.nan})
    with pytest.raises(ValueError, match=r"^imu\.gravity\[z\]: inf is not finite$"):
        runtime_settings({**DEFAULTS, "imu.gravity": [0.0, 0.0, math.inf]})
    with pytest.raises(ValueError, match=r"^start_position = 1\.5 is out of range \[0\.001, "):
        structure({**DEFAULTS, "start_position": 1.5})
    with pytest.raises(ValueError, match=r"^backend: 'gpu' is not one of auto, fast, reference"):
        structure({**DEFAULTS, "backend": "gpu"})
    with pytest.raises(ValueError, match=r"^publish_clock: expected true or false, got 1"):
        structure({**DEFAULTS, "publish_clock": 1})


def test_driver_applies_latest_valid_command_and_resets_continuously():
    params = load_params(overrides={"integrator.dt": 1e-4})
    d = AxisDriver(Session(params, output_period=1e-3), runtime_settings(DEFAULTS), "base")
    good, nan, later = TwistStamped(), TwistStamped(), TwistStamped()
    good.twist.linear.z, nan.twist.linear.z, later.twist.linear.z = 0.01, math.nan, 0.02
    force = WrenchStamped()
    force.wrench.force.z = 100.0
    rejected = d.handover(
        Handover(
            received=[
                Received(CMD_VEL, good, 0),
                Received(CMD_VEL, nan, 0),
                Received(CMD_FORCE, force, 0),
                Received(CMD_VEL, later, 0),
            ]
        )
    )
    assert [r.received.msg for r in rejected] == [nan]
    assert d.session.command.feed_velocity == 0.02 and d.session.command.load.force[2] == 100.0
    for _ in range(5):
        _, t_ns = d.advance()
    assert t_ns == 5_000_000
    d.handover(Handover(reset=True))
    assert d.session.command.feed_velocity == 0.0 and d.session.t == 0.0
    _, t_ns = d.advance()
    assert t_ns == 6_000_000  # stamps go on across a reset


def test_servo_driver_refuses_a_load_its_motor_cannot_hold():
    """D21: cmd_force within limits.max_force (20 kN) but beyond the servo drive's holding
    force (11.8 kN) back-drove the axis off the screw; it is rejected with the reason and the
    load before stays."""
    params = load_params(overrides={"integrator.dt": 5e-5, "drive.model": "servo"})
    d = AxisDriver(Session(params, output_period=1e-3), runtime_settings(DEFAULTS), "base")
    held, beyond = WrenchStamped(), WrenchStamped()
    held.wrench.force.z, beyond.wrench.force.z = 8000.0, DEFAULTS["limits.max_force"]
    rejected = d.handover(
        Handover(received=[Received(CMD_FORCE, held, 0), Received(CMD_FORCE, beyond, 0)])
    )
    assert [r.received.msg for r in rejected] == [beyond]
    assert re.match(
        r"wrench\.force\.z: axial load 20000 N exceeds what the drive holds at its "
        r"torque limit: .* = 11781 N",
        rejected[0].reason,
    ), rejected[0].reason
    assert d.session.command.load.force[2] == 8000.0


def test_output_messages_of_one_period():
    params = load_params(overrides={"integrator.dt": 1e-4})
    s = Session(params, output_period=1e-3).advance(1)
    frames = outputs.Frames("base", "acc", "joint")
    out = dict(convert.output_messages(s, 0, 1_000_000, frames, (0.0, 0.0, 9.81), True, True))
    assert set(out) == {
        "accel",
        "imu",
        "deflection",
        "pose",
        "joint_states",
        "contact",
        "following_error",
        "clock",
    }
    imu = out["imu"]
    assert imu.orientation_covariance[0] == -1.0 and imu.angular_velocity_covariance[0] == -1.0
    assert imu.linear_acceleration.z == pytest.approx(out["accel"].accel.linear.z + 9.81)
    assert out["pose"].pose.position.z == out["joint_states"].position[0]
    assert out["joint_states"].name == ["joint"] and out["imu"].header.frame_id == "acc"
    dims = out["contact"].layout.dim
    assert [d.label for d in dims] == [
        ",".join(outputs.CONTACT_ROWS),
        ",".join(outputs.CONTACT_COLUMNS),
    ]
    assert len(out["contact"].data) == dims[0].stride == 6
    assert out["clock"].clock.nanosec == 1_000_000


def test_servo_state_of_one_period():
    """servo/state (servo mode): the drive's quantities labelled in the layout, the current as
    torque / K_t, the following error as worktable/following_error; none in kinematic mode."""
    params = load_params(
        overrides={"integrator.dt": 1e-4, "drive.model": "servo", "drive.torque_limit": 0.5}
    )
    session = Session(
        params,
        output_period=1e-3,
        cascade=default_cascade({"servo.cycle": 5e-4}),
        command=AxisCommand(feed_velocity=0.05),
    )
    s = session.advance(20)
    frames = outputs.Frames("base", "acc", "joint", "motor", torque_constant=2.5)
    for i in (0, 19):
        out = dict(convert.output_messages(s, i, 1_000_000, frames, (0.0, 0.0, 0.0), True, False))
        state = out["servo_state"]
        assert [(d.label, d.size, d.stride) for d in state.layout.dim] == [
            (",".join(outputs.SERVO_STATE), 5, 5)
        ]
        torque, current, velocity_error, saturated, error = state.data
        assert torque == out["joint_states"].effort[1] == s.motor_torque[i]
        assert current == pytest.approx(torque / 2.5, rel=1e-12)
        assert velocity_error == s.velocity_error[i]
        assert error == out["following_error"].data
        assert saturated in (0.0, 1.0) and abs(torque) <= 0.5 + 1e-12
    # a 0.5 N·m limit against the start of a 50 mm/s move: the velocity loop saturates
    assert s.torque_saturated.max() == 1.0 and np.abs(s.velocity_error).max() > 1.0
    kinematic = Session(load_params(overrides={"integrator.dt": 1e-4}), output_period=1e-3)
    out = convert.output_messages(
        kinematic.advance(1),
        0,
        1_000_000,
        outputs.Frames("base", "acc", "joint"),
        (0.0, 0.0, 0.0),
        True,
        False,
    )
    assert "servo_state" not in dict(out)


def test_typed_overrides_are_checked_before_rcl_drops_them():
    """rcl drops a -p value whose type differs from the params file's: check it first."""
    model = "model.integrator.max_iterations:=3"
    assert check_overrides(
        [
            "--ros-args",
            "-p",
            "speed_factor:=2",
            "-p",
            "record.path:=",
            "-p",
            "excitation.amplitude:=[0, 0, 10]",
            "-p",
            model,
        ]
    ) == [
        "--ros-args",
        "-p",
        "speed_factor:=2.0",
        "-p",
        'record.path:=""',
        "-p",
        "excitation.amplitude:=[0.0, 0.0, 10.0]",
        "-p",
        model,
    ]
    with pytest.raises(ValueError, match="speed_factor:=banana: expected a number"):
        check_overrides(["-p", "speed_factor:=banana"])
    with pytest.raises(ValueError, match="publish_clock"):
        check_overrides(["-p", "feed_axis:publish_clock:=1"])


def test_model_list_overrides_become_double_arrays():
    """A model.imperfections list: checked entry by entry, and written as one double array
    (rcl takes no list of ints and doubles mixed)."""
    key = "model.imperfections.preload_schedule_km"
    assert check_overrides(["-p", f"{key}:=[0, 2.5]"]) == ["-p", f"{key}:=[0.0, 2.5]"]
    with pytest.raises(ValueError, match=r"preload_schedule_fraction\[1\] = 1.5 is out of"):
        check_overrides(["-p", "model.imperfections.preload_schedule_fraction:=[1, 1.5]"])


def test_record_start_answers_name_their_bag():
    for template in (STARTED, ALREADY):
        assert recording_path(template.format(path="/runs/a b/bag")) == "/runs/a b/bag"
    for refusal in (
        "record.path is empty: set it to a bag directory that does not exist yet",
        "bag /runs/x exists already",
        STARTED.format(path=""),
    ):
        assert recording_path(refusal) is None


@pytest.mark.parametrize(
    ("stamp_s", "fresh"),
    [
        (100.0, True),  # the twin's own stamp (its clock: 100 s)
        (103.0, True),  # ROS time (the node clock: 103 s, the model 3 s behind)
        (104.0, True),  # ahead of ROS time by less than command_max_age
        (98.5, False),  # older than the twin's clock by more than command_max_age
        (104.5, False),  # ahead of ROS time by more than command_max_age
    ],
)
def test_a_command_stamp_is_fresh_on_the_twin_clock_or_the_node_clock(stamp_s, fresh):
    """Issue 22 item 3: with the model 3 s behind ROS time, a stamp within command_max_age (1 s)
    of the span from the twin's clock to the node clock is applied, one outside is refused."""
    params = load_params(overrides={"integrator.dt": 1e-4})
    d = AxisDriver(Session(params, output_period=1e-3), runtime_settings(DEFAULTS), "base")
    msg = TwistStamped()
    msg.header.stamp = Time(sec=int(stamp_s), nanosec=round(stamp_s % 1 * 1e9))
    msg.twist.linear.z = 0.01
    rejected = d.handover(Handover(received=[Received(CMD_VEL, msg, 100 * 10**9, 103 * 10**9)]))
    assert bool(rejected) is not fresh
    if rejected:
        assert "header.stamp" in rejected[0].reason
    assert Received(CMD_VEL, msg, 5, None).window(1.0) == (5e-9, 1.0)  # on /clock: one clock


@pytest.mark.parametrize(
    "name,value",
    [
        ("speed_factor", 5e-324),
        ("speed_factor", 1e-12),
        ("limits.max_force", 5e-324),
        ("command_timeout", 5e-324),
        ("command_max_age", 5e-324),
        ("max_lag", 5e-324),
        ("imu.gravity", [1e308, 1e308, 1e308]),
    ],
)
def test_run_time_values_no_axis_can_live_with_are_refused(name, value):
    """Issue 23: each of these was accepted and stopped the model (speed_factor) or every
    command (timeouts) for good."""
    with pytest.raises(ValueError, match=rf"{re.escape(name)}(\[x\])? = .* out of range"):
        runtime_settings({**DEFAULTS, name: value})


def test_zero_still_means_off_where_it_did():
    s = runtime_settings(
        {**DEFAULTS, "speed_factor": 0.0, "command_timeout": 0.0, "command_max_age": 0.0}
    )
    assert (s.speed_factor, s.command_timeout, s.command_max_age) == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=r"out of range 0 \(off\) or \[0.01, 1000\]"):
        runtime_settings({**DEFAULTS, "speed_factor": 0.001})
