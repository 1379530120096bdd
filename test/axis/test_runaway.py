# SPDX-License-Identifier: Apache-2.0
"""Defect D21 (issue 20): under the stress fuzz, the servo drive's table once ran to 1.5 m, far
past its soft limits, and the model stopped on a Newton failure. The cause: limits.max_force
(20 kN) allows an axial load the motor cannot hold at its torque limit (T_max / p = 11.8 kN
for the default drive, T = F·P_h/2π), so a sustained load back-drove the saturated motor to
3.4 m/s and off the end of the screw. Such a load is now refused, with both figures, and a nut
that leaves the screw all the same stops the run with that said, not with a Newton failure.
In-process on the model's own clock, no ROS."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ballscrew_ros.node_settings import node_model_overrides
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.session import AxisCommand, OffTheScrewError, Session


def servo_session(**kw) -> Session:
    params = load_params(
        overrides={**node_model_overrides(), "integrator.dt": 5e-5, "drive.model": "servo"}
    )
    return Session(params, output_period=1e-3, backend="fast", **kw)


def test_the_holding_force_is_the_torque_limit_through_the_lead():
    s = servo_session()
    drive = s.model.drive
    assert s.holding_force == pytest.approx(drive.torque_limit / drive.lead_per_rad, rel=1e-12)
    # the default drive: 30 N·m through a 16 mm lead
    assert s.holding_force == pytest.approx(30.0 * 2 * np.pi / 0.016, rel=1e-9)


def test_a_load_just_below_the_holding_force_is_held_in_place():
    s = servo_session()
    z0 = s.joint_position
    s.set_command(AxisCommand(load=Load.axial(0.95 * s.holding_force)))
    out = s.advance(2500)
    # the step load saturates the torque for a while (the loop's response overshoots the 95 %:
    # seen 1.2 s at the limit, the table pushed 0.3 mm and brought back), then the position
    # loop holds: the table gives by the axial and torsional compliance (tens of µm), it does
    # not run; the torque below its limit
    assert abs(out.nut_position[-1] + out.q[-1, 2] - z0) < 2e-4
    assert abs(out.feed_velocity[-200:]).max() < 1e-4
    assert out.torque_saturated[-200:].max() == 0.0
    assert abs(out.motor_torque[-1]) == pytest.approx(0.95 * s.model.drive.torque_limit, rel=0.05)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_load_beyond_the_holding_force_is_refused_with_both_figures(sign):
    s = servo_session()
    before = s.command
    with pytest.raises(
        ValueError,
        match=r"axial load -?20000 N exceeds what the drive holds at "
        r"its torque limit: drive\.torque_limit 30 N·m .* "
        r"= 11781 N",
    ):
        s.set_command(AxisCommand(load=Load.axial(sign * 20000.0)))
    assert s.command == before  # nothing changed
    z0 = s.joint_position
    s.advance(200)
    assert abs(s.joint_position - z0) < 1e-5


def test_a_start_under_a_load_beyond_the_holding_force_is_refused():
    with pytest.raises(ValueError, match="exceeds what the drive holds"):
        servo_session(command=AxisCommand(load=Load.axial(15000.0)))


def test_the_table_weight_counts_toward_the_load():
    s = servo_session(axial_weight=-0.5 * 11781.0)
    s.set_command(AxisCommand(load=Load.axial(-0.45 * s.holding_force)))  # 95 % in all
    with pytest.raises(ValueError, match="exceeds what the drive holds"):
        s.set_command(AxisCommand(load=Load.axial(-0.55 * s.holding_force)))


def test_the_kinematic_axis_takes_any_load():
    params = load_params(overrides={"integrator.dt": 5e-5})
    s = Session(params, output_period=1e-3, backend="fast")
    assert s.holding_force == np.inf
    s.set_command(AxisCommand(load=Load.axial(20000.0)))


def test_a_nut_past_the_end_of_the_screw_stops_the_run_and_says_so():
    s = servo_session()
    s.advance(1)
    # put the nut 1 mm past where its far end meets the screw's end (no command can: see above)
    g = s.params.geometry
    from ballscrew_ros.params import nut_half_length

    beyond = g.screw_length - nut_half_length(g) + 1e-3 - s.nut_position
    s.state = dataclasses.replace(s.state, travel=s.state.travel + beyond)
    with pytest.raises(
        OffTheScrewError,
        match=r"the nut ran off the screw \(centre at "
        r"0\.9\d+ m",
    ):
        s.advance(1)
