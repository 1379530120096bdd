# SPDX-License-Identifier: Apache-2.0
"""axis_session: the one place the node and replay build a run's Session from the node's
structure and parameter values (the table's weight from axis.gravity_axial, the cascade from
servo.* in servo mode, the backend a replay may replace). In-process, no ROS."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ballscrew_ros.axis.session_factory import axis_session
from ballscrew_ros.axis.settings import structure
from ballscrew_ros.node_settings import node_defaults, node_model_overrides
from ballscrew_ros.params import load_params


def node_values(**changes) -> dict:
    return {**node_defaults(), "backend": "reference", **changes}


def test_the_structure_and_the_weight_of_a_vertical_axis():
    values = node_values(
        **{
            "axis.gravity_axial": -9.81,
            "start_position": 0.3,
            "publish_rate": 500,
            "pose_rate": 50,
            "fixed_position": True,
        }
    )
    params = load_params(overrides={"integrator.dt": 1e-4})
    s = axis_session(structure(values), params, values)
    # F_w = g_axial · m_table along z, on top of the command's force
    assert s.weight == pytest.approx([0.0, 0.0, -9.81 * params.geometry.table_mass], rel=1e-12)
    assert s.start_position == 0.3 and s.fixed_position
    assert s.output_period == pytest.approx(2e-3, rel=1e-12)
    assert s.backend.name == "reference" and s.cascade is None  # kinematic drive
    level = axis_session(structure(node_values()), params, node_values())
    assert np.all(level.weight == 0.0)


def test_the_cascade_comes_from_the_servo_values_and_a_replay_may_change_the_backend():
    values = node_values(**{"servo.cycle": 5e-4, "servo.kv": 42.0})
    params = load_params(overrides={**node_model_overrides(), "integrator.dt": 5e-5})
    s = axis_session(structure(values), params, values)
    assert s.cascade is not None
    assert dataclasses.asdict(s.cascade.settings) | {
        "cycle": 5e-4,
        "kv": 42.0,
    } == dataclasses.asdict(s.cascade.settings)
    values["backend"] = "auto"
    assert (
        axis_session(structure(values), params, values, backend="reference").backend.name
        == "reference"
    )


def test_a_bad_value_is_named():
    values = node_values(**{"servo.cycle": 3e-5})  # not a whole number of integrator steps
    params = load_params(overrides={**node_model_overrides(), "integrator.dt": 5e-5})
    with pytest.raises(ValueError, match="servo.cycle"):
        axis_session(structure(values), params, values)
