# SPDX-License-Identifier: Apache-2.0
"""The schema layer: the shipped config/ballscrew.yaml and the parameter dataclasses agree, the
one validator names field, value and range, and scenario and study files share one vocabulary."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from ballscrew_ros.operating_point import FEED_KEYS, checked_feed, feed_from_units
from ballscrew_ros.params import (
    DEFAULT_CONFIG,
    GROUPS,
    ModelParams,
    ParameterError,
    build_params,
    from_dict,
    read_yaml,
    to_dict,
)
from ballscrew_ros.schema import check_number, field_spec, field_types, flatten
from ballscrew_ros.simulate import SCENARIO_KEYS, build_scenario, scenario_from_mapping
from ballscrew_ros.study.spec import StudyError, study_from_mapping
from ballscrew_ros.yaml_io import read_yaml_file

REPO_CONFIG = Path(__file__).resolve().parents[1] / "config" / "ballscrew.yaml"


def _schema_keys() -> set[str]:
    return {f"{group}.{f.name}" for group, cls in GROUPS.items() for f in dataclasses.fields(cls)}


def test_the_shipped_yaml_holds_every_field_and_nothing_else():
    shipped = read_yaml_file(REPO_CONFIG)
    assert set(flatten(shipped, "config")) == _schema_keys()


def test_the_package_reads_the_repository_file():
    assert DEFAULT_CONFIG.resolve().read_bytes() == REPO_CONFIG.read_bytes()


def test_the_shipped_values_have_the_field_types_and_lie_in_range():
    shipped = read_yaml_file(REPO_CONFIG)
    params = build_params(shipped)         # every key required, every value checked
    for group, cls in GROUPS.items():
        kinds = field_types(cls)
        for f in dataclasses.fields(cls):
            raw = shipped[group][f.name]
            kind, optional = kinds[f.name]
            if raw is None:
                assert optional, f"{group}.{f.name}: null in the YAML but not optional"
                continue
            value = getattr(getattr(params, group), f.name)
            assert type(value) is kind and value == raw, (group, f.name)
            spec = field_spec(f)
            if kind is str:
                assert value in spec.choices
            elif kind is not bool:
                assert spec.lo is None or value >= spec.lo
                assert spec.hi is None or value <= spec.hi


def test_the_dataclasses_carry_no_defaults_of_their_own():
    for cls in (ModelParams, *GROUPS.values()):
        for f in dataclasses.fields(cls):
            assert f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING, \
                f"{cls.__name__}.{f.name} has a default outside config/ballscrew.yaml"
    with pytest.raises(TypeError):
        ModelParams()  # type: ignore[call-arg]


def test_a_yaml_missing_a_field_or_holding_an_extra_one_is_refused(tmp_path):
    tree = read_yaml(REPO_CONFIG)
    del tree["damping"]["zeta"]
    with pytest.raises(ParameterError, match=r"damping\.zeta: missing"):
        build_params(tree)
    tree = read_yaml(REPO_CONFIG)
    tree["damping"]["zeta2"] = 0.1
    with pytest.raises(ParameterError, match=r"damping\.zeta2: unknown parameter"):
        build_params(tree)


def test_from_dict_fills_missing_keys_from_the_shipped_yaml():
    p = from_dict({"damping": {"zeta": 0.02}})
    expected = to_dict(build_params(read_yaml(REPO_CONFIG)))
    expected["damping"]["zeta"] = 0.02
    assert to_dict(p) == expected


@pytest.mark.parametrize("kw, words", [
    ({"value": 3.0, "lo": 0.0, "hi": 2.0, "unit": "m/s"}, ["v = 3 m/s", "[0, 2] m/s"]),
    ({"value": 0.0, "lo": 0.0, "lo_open": True}, ["v = 0", "(0, inf]"]),
    ({"value": "x", "parse_text": True}, ["v: expected a number", "'x'"]),
    ({"value": True}, ["expected a number"]),
    ({"value": 2.5, "whole": True}, ["whole number", "2.5"]),
    ({"value": math.inf}, ["not finite"]),
])
def test_the_one_validator_names_field_value_and_range(kw, words):
    value = kw.pop("value")
    with pytest.raises(ValueError) as err:
        check_number("v", value, **kw)
    assert all(w in str(err.value) for w in words), err.value


def test_the_flattener():
    assert flatten({"a": {"b": 1, "c": 2}}, "x") == {"a.b": 1, "a.c": 2}
    assert flatten({"a.b": 1}, "x", dotted_ok=True) == {"a.b": 1}
    with pytest.raises(ParameterError, match="x: a: expected a mapping"):
        flatten({"a": 1}, "x", ParameterError)


def test_scenario_and_study_take_the_same_feed_keys():
    assert set(FEED_KEYS) <= set(SCENARIO_KEYS)
    lead = 0.016
    base = {"name": "s", "kind": "time_history", "load": {"amplitude": 100.0, "omega": 50.0},
            "time_history": {"duration": 0.01}}
    for key, value in (("rpm", 600), ("feed_mm_min", 9600), ("feed_m_s", 0.16)):
        scenario = build_scenario(scenario_from_mapping({key: value}), {})
        study = study_from_mapping({**base, "axis": {key: value}})
        assert scenario.feed_velocity == pytest.approx(0.16)
        assert study.cases[0].axis.feed_velocity == pytest.approx(0.16)
        assert checked_feed(key, key, value, lead) == pytest.approx(0.16)
    old = study_from_mapping({**base, "axis": {"screw_speed_rpm": 600}})
    assert old.cases[0].axis.feed_velocity == feed_from_units(rpm=600, lead=lead)
    with pytest.raises(StudyError, match="axis: give one of"):
        study_from_mapping({**base, "axis": {"rpm": 600, "feed_mm_min": 100}})
    with pytest.raises(StudyError, match=r"axis\.feed_mm_min.*out of range \[-2, 2\] m/s"):
        study_from_mapping({**base, "axis": {"feed_mm_min": 200000}})
    with pytest.raises(StudyError, match=r"axis\.rpm = 7000 is out of range \[-6000, 6000\]"):
        study_from_mapping({**base, "axis": {"rpm": 7000}})
