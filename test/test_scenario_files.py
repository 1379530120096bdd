# SPDX-License-Identifier: Apache-2.0
"""Scenario files are checked by the schema (schema.py Spec/param, as config/ballscrew.yaml's
model groups are): a value is taken as it is typed, vectors are three numbers, each key is
checked in its own unit and an error names the key. And every file shipped in config/ loads."""

from __future__ import annotations

import array
from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.motion.gcode import parse
from ballscrew_ros.node_settings import (
    MODEL_PREFIX,
    NODE_PARAMETERS,
    check_parameter,
    has_yaml_type,
    read_node_defaults,
    ros_parameters,
)
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import ParameterError, build_params, load_params, read_yaml
from ballscrew_ros.schema import Spec, check_vector3
from ballscrew_ros.simulate import build_scenario, scenario_from_mapping
from ballscrew_ros.study.spec import StudyError, load_study, study_from_mapping
from ballscrew_ros.yaml_io import read_yaml_file

CONFIG = Path(__file__).resolve().parents[1] / "config"


def _scenario(data: dict):
    return build_scenario(scenario_from_mapping(data, "s.yaml"), {})


@pytest.mark.parametrize(
    "data, message",
    [
        # a bool must be a bool: "no" is a truthy string, the opposite of what was written
        ({"fixed_position": "no"}, "s.yaml: fixed_position: expected true or false, got 'no'"),
        # a text is not iterated into (5, 0, 0) N, nor a bool taken as 1 N
        ({"force": "500"}, "s.yaml: force: expected 3 numbers [x, y, z], got '500'"),
        ({"force": [True, 0, 0]}, "s.yaml: force[x]: expected a number, got True"),
        ({"force": [0, 0]}, "s.yaml: force: expected 3 numbers [x, y, z], got 2"),
        (
            {"excitation": {"amplitude": [0, 0, "5"], "omega": 10}},
            "s.yaml: excitation.amplitude[z]: expected a number, got '5'",
        ),
        # a text is no number, as a study refuses it
        ({"duration": "0.01"}, "s.yaml: duration: expected a number, got '0.01'"),
        ({"dt": "1e-5"}, "s.yaml: dt: expected a number, got '1e-5'"),
        ({"position": "0.5"}, "s.yaml: position: expected a number, got '0.5'"),
        # a screw speed is reported in its own unit, not as a feed velocity
        ({"rpm": 60000}, "s.yaml: rpm = 60000 1/min is out of range [-6000, 6000] 1/min"),
        (
            {"feed_mm_min": 200000},
            "s.yaml: feed_mm_min = 200000 mm/min is out of range [-120000, 120000] mm/min",
        ),
        # ω < 0 names the key (was: a bare ValueError from the command check)
        (
            {"excitation": {"amplitude": [0, 0, 1], "omega": -5}},
            "s.yaml: excitation.omega = -5 rad/s is out of range [0, 1e+06] rad/s",
        ),
        (
            {"excitation": {"omega": 5, "force": [0, 0, 1]}},
            "s.yaml: excitation: expected {amplitude: [x, y, z], omega}",
        ),
        ({"position": 1.0}, "s.yaml: position = 1 is out of range (0, 1)"),
        ({"duration": 0}, "s.yaml: duration = 0 s is out of range (0, inf] s"),
        ({"dt": 1e-2}, "s.yaml: dt = 0.01 s is out of range (0, 0.001] s"),
        ({"output_period": -1.0}, "s.yaml: output_period = -1 s is out of range (0, 1] s"),
        (
            {"feed_m_s": 0.1, "rpm": 60},
            "scenario: give one of feed_mm_min, feed_m_s, rpm, not feed_m_s, rpm",
        ),
        ({"speed": 3}, "s.yaml: speed: unknown scenario key"),
    ],
)
def test_a_bad_scenario_value_is_refused_naming_the_key(data, message):
    with pytest.raises(ParameterError) as err:
        _scenario(data)
    assert message in str(err.value)


def test_a_good_scenario_is_taken_in_si():
    s = _scenario(
        {
            "rpm": 600,
            "force": [0, 0, 5000],
            "position": 0.25,
            "excitation": {"amplitude": [0.0, 0, 100], "omega": 50},
            "fixed_position": False,
            "duration": 0.01,
            "dt": 1e-5,
            "output_period": None,
        }
    )
    assert s.feed_velocity == pytest.approx(600 * 0.016 / 60, rel=1e-12)
    assert s.load == Load((0.0, 0.0, 5000.0), (0.0, 0.0, 100.0), 50.0)
    assert (s.position, s.duration, s.fixed_position) == (0.25, 0.01, False)
    assert s.params.integrator.dt == 1e-5 and s.output_period is None


def test_a_long_lead_turns_an_allowed_screw_speed_into_a_too_fast_feed():
    with pytest.raises(
        ParameterError,
        match=r"scenario: rpm = 6000 1/min at geometry\.lead = "
        r"0\.05 m is a feed velocity of 5 m/s",
    ):
        _scenario({"rpm": 6000, "params": {"geometry": {"lead": 0.05}}})


# -- every shipped file loads ---------------------------------------------------------------
def _files(folder: str, pattern: str) -> list[Path]:
    found = sorted((CONFIG / folder).glob(pattern))
    assert found, f"no {pattern} in config/{folder}"
    return found


@pytest.mark.parametrize("path", _files("scenarios", "*.yaml"), ids=lambda p: p.name)
def test_every_shipped_scenario_loads(path):
    s = build_scenario(scenario_from_mapping(read_yaml(path), str(path)), {})
    s.check()
    assert s.duration > 0 and any(s.load.force)


@pytest.mark.parametrize("path", _files("studies", "*.yaml"), ids=lambda p: p.name)
def test_every_shipped_study_loads(path):
    study = load_study(path)
    assert study.cases and study.name


@pytest.mark.parametrize("path", _files("programs", "*.nc"), ids=lambda p: p.name)
def test_every_shipped_program_parses(path):
    max_force = read_node_defaults()["limits.max_force"]
    program = parse(path.read_text(), max_force=max_force)
    assert program.blocks


def test_the_shipped_model_and_node_params_load():
    build_params(read_yaml(CONFIG / "ballscrew.yaml"))  # every key given and in range
    assert read_node_defaults(CONFIG / "feed_axis.yaml")


@pytest.mark.parametrize("path", _files("machine", "*.yaml"), ids=lambda p: p.name)
def test_every_shipped_machine_overlay_holds_node_and_model_values(path):
    values = ros_parameters(read_yaml_file(path), str(path))
    model = {
        k.removeprefix(MODEL_PREFIX): v for k, v in values.items() if k.startswith(MODEL_PREFIX)
    }
    load_params(overrides=model)
    for name, value in values.items():
        if name.startswith(MODEL_PREFIX):
            continue
        assert name in NODE_PARAMETERS, f"{path.name}: {name}"
        assert has_yaml_type(NODE_PARAMETERS[name].kind, value), f"{path.name}: {name}"
        check_parameter(name, value, ParameterError)


@pytest.mark.parametrize(
    "tree, message",
    [
        (
            {"preload": {"axial_preload": "1690"}},
            "s.yaml: params.preload.axial_preload: expected a number, got '1690'",
        ),
        (
            {"shaft": {"deformable": "no"}},
            "s.yaml: params.shaft.deformable: expected true or false",
        ),
        ({"bogus": {"x": 1}}, "s.yaml: params.bogus: unknown parameter group"),
    ],
)
def test_a_scenarios_model_values_are_taken_as_typed(tree, message):
    with pytest.raises(ParameterError) as err:
        _scenario({"params": tree})
    assert message in str(err.value)


def test_a_studys_model_values_are_taken_as_typed():
    base = {"name": "s", "kind": "time_history", "time_history": {"duration": 0.01}}
    with pytest.raises(
        StudyError,
        match=r"model: preload\.axial_preload: expected a number, "
        r"got '1690'",
    ):
        study_from_mapping({**base, "model": {"preload": {"axial_preload": "1690"}}})
    with pytest.raises(
        StudyError,
        match=r"cases\[0\]\.set: shaft\.deformable: expected true "
        r"or false, got 'no'",
    ):
        study_from_mapping({**base, "cases": [{"label": "a", "set": {"shaft.deformable": "no"}}]})
    assert study_from_mapping({**base, "model": {"preload": {"axial_preload": 1690}}}).cases


def test_a_node_params_files_model_values_are_taken_as_typed(tmp_path):
    tampered = tmp_path / "feed_axis.yaml"
    text = (CONFIG / "feed_axis.yaml").read_text()
    assert "dt: 5.0e-5" in text
    tampered.write_text(text.replace("dt: 5.0e-5", 'dt: "5.0e-5"'))
    with pytest.raises(
        ParameterError,
        match=r"model\.integrator\.dt: expected a number, "
        r"got '5\.0e-5'",
    ):
        read_node_defaults(tampered)


def test_a_vector_is_any_ordered_collection_of_three_numbers():
    """rclpy gives a DOUBLE_ARRAY parameter set at run time as an array.array: still a vector."""
    spec = Spec(lo=-10.0, hi=10.0, unit="N")
    for value in (
        [0, 0, 1.5],
        (0.0, 0.0, 1.5),
        array.array("d", [0, 0, 1.5]),
        np.array([0.0, 0.0, 1.5]),
    ):
        assert check_vector3("f", value, spec, ParameterError) == (0.0, 0.0, 1.5)
    for value, words in (
        ("1.5", "expected 3 numbers [x, y, z], got '1.5'"),
        ({"x": 1, "y": 2, "z": 3}, "expected 3 numbers"),
        ({1.0, 2.0, 3.0}, "expected 3 numbers"),
        ([0, 0, 11], "f[z] = 11 N is out of range [-10, 10] N"),
        ([0, None, 1], "f[y]: expected a number, got None"),
    ):
        with pytest.raises(ParameterError) as err:
            check_vector3("f", value, spec, ParameterError)
        assert words in str(err.value)
