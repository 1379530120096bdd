# SPDX-License-Identifier: Apache-2.0
"""The schema layer: the shipped config/ballscrew.yaml and the parameter dataclasses agree, the
shipped config/feed_axis.yaml and the node's parameter descriptions agree, the one validator
names field, value and range, and scenario and study files share one vocabulary."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from ballscrew_ros.axis.settings import Settings, Structure, runtime_settings
from ballscrew_ros.node_settings import (
    NODE_CONFIG,
    NODE_PARAMETERS,
    RUN_TIME,
    WHEN_USED,
    default_profile,
    node_defaults,
    read_node_defaults,
    ros_parameters,
)
from ballscrew_ros.operating_point import FEED_KEYS, checked_feed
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
from ballscrew_ros.servo import ProfileLimits, ServoLimits
from ballscrew_ros.session import default_limits
from ballscrew_ros.simulate import SCENARIO_KEYS, build_scenario, scenario_from_mapping
from ballscrew_ros.study.spec import StudyError, study_from_mapping
from ballscrew_ros.units import feed_from_rpm
from ballscrew_ros.yaml_io import read_yaml_file

REPO_CONFIG = Path(__file__).resolve().parents[1] / "config" / "ballscrew.yaml"
REPO_NODE_CONFIG = REPO_CONFIG.parent / "feed_axis.yaml"


def _schema_keys() -> set[str]:
    return {f"{group}.{f.name}" for group, cls in GROUPS.items() for f in dataclasses.fields(cls)}


def test_the_shipped_yaml_holds_every_field_and_nothing_else():
    shipped = read_yaml_file(REPO_CONFIG)
    assert set(flatten(shipped, "config")) == _schema_keys()


def test_the_package_reads_the_repository_file():
    assert DEFAULT_CONFIG.resolve().read_bytes() == REPO_CONFIG.read_bytes()


def test_the_shipped_values_have_the_field_types_and_lie_in_range():
    shipped = read_yaml_file(REPO_CONFIG)
    params = build_params(shipped)  # every key required, every value checked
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
            assert f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING, (
                f"{cls.__name__}.{f.name} has a default outside config/ballscrew.yaml"
            )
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


def _node_disagreements(path: Path) -> list[str]:
    """Where a params file of the node and the node's descriptions disagree, checked here
    without the package's loader: every described parameter (but the namespaced ones, which a
    file must not set) has a value of exactly its YAML type (rcl reads the file too and keeps
    that type) inside its range or choices; every key is described or a key of the model tree."""
    values = ros_parameters(read_yaml_file(path), str(path))
    out = []
    for name, p in NODE_PARAMETERS.items():
        if p.namespaced or name not in values:
            out += (
                [f"{name}: set, but namespaced"]
                if name in values
                else []
                if p.namespaced
                else [f"{name}: missing"]
            )
            continue
        value, spec = values[name], p.spec
        if p.kind is list:
            ok = type(value) is list and len(value) == 3 and all(type(x) is float for x in value)
        else:
            ok = type(value) is p.kind
        if not ok:
            out.append(f"{name}: {value!r} is not of type {p.kind.__name__}")
        elif p.kind in (int, float) and not (
            (spec.lo is None or value >= spec.lo) and (spec.hi is None or value <= spec.hi)
        ):
            out.append(f"{name}: {value!r} out of range")
        elif spec.choices and value not in spec.choices:
            out.append(f"{name}: {value!r} not a choice")
    for key in values:
        if key.startswith("model."):
            group, _, field = key.removeprefix("model.").partition(".")
            if group not in GROUPS or field not in {
                f.name for f in dataclasses.fields(GROUPS[group])
            }:
                out.append(f"{key}: not a model parameter")
        elif key not in NODE_PARAMETERS:
            out.append(f"{key}: not described")
    return out


def test_the_shipped_node_yaml_and_the_node_descriptions_agree():
    assert NODE_CONFIG.resolve().read_bytes() == REPO_NODE_CONFIG.read_bytes()
    assert _node_disagreements(REPO_NODE_CONFIG) == []
    assert read_node_defaults(REPO_NODE_CONFIG) == node_defaults()
    assert set(node_defaults()) == set(NODE_PARAMETERS)


@pytest.mark.parametrize(
    "old, new, name",
    [
        ("max_speed: 0.5 ", "max_speed: 50.0 ", "limits.max_speed"),  # out of range
        ("publish_rate: 1000 ", "publish_rate: 1000.0 ", "publish_rate"),  # float for an int
        ("max_jerk: 100.0 ", "max_jerk: 100 ", "servo.max_jerk"),  # int for a float
        ("gravity: [0.0, 0.0, 0.0]", "gravity: [0.0, 0.0]", "imu.gravity"),  # two numbers
        ("backend: auto ", "backend: fastest ", "backend"),  # not a choice
        ("    pose_rate: 100 ", "    # pose_rate: 100 ", "pose_rate"),  # missing
        ("    speed_factor:", "    frame_id: base\n    speed_factor:", "frame_id"),  # namespaced
        ("    speed_factor:", "    speed_limit: 1.0\n    speed_factor:", "speed_limit"),  # unknown
        ("        dt: 5.0e-5", "        dtt: 1.0e-5", "model.integrator.dtt"),  # not in the model
    ],
)
def test_a_tampered_node_yaml_disagrees_and_is_refused(tmp_path, old, new, name):
    text = REPO_NODE_CONFIG.read_text()
    assert text.count(old) == 1, old
    tampered = tmp_path / "feed_axis.yaml"
    tampered.write_text(text.replace(old, new))
    if name.startswith("model."):
        assert _node_disagreements(tampered) == [f"{name}: not a model parameter"]
    else:
        assert [d.split(":")[0] for d in _node_disagreements(tampered)] == [name]
    with pytest.raises(ParameterError, match=rf"feed_axis\.yaml: .*{name}"):
        read_node_defaults(tampered)


def test_a_model_value_in_the_node_yaml_is_checked_by_the_model_schema(tmp_path):
    tampered = tmp_path / "feed_axis.yaml"
    tampered.write_text(REPO_NODE_CONFIG.read_text().replace("dt: 5.0e-5", "dt: -1.0"))
    with pytest.raises(ParameterError, match=r"model\.integrator\.dt = -1 s is out of range"):
        read_node_defaults(tampered)


def test_every_node_parameter_is_described_for_ros():
    """What ros/parameters.py needs to build a descriptor, and what the YAML says of the rest."""
    text = " ".join(
        line.strip().lstrip("#").strip() for line in REPO_NODE_CONFIG.read_text().splitlines()
    )
    for name, p in NODE_PARAMETERS.items():
        spec = p.spec
        assert p.kind in (bool, int, float, str, list), name
        if p.kind in (int, float):  # a ROS range needs both ends
            assert spec.lo is not None and spec.hi is not None, name
        elif p.kind is not list:  # a vector's range bounds each component (imu.gravity)
            assert spec.lo is None and spec.hi is None, name
        assert bool(spec.unit) == ("{unit}" in spec.doc), f"{name}: the unit in the description"
        assert bool(spec.choices) == ("{choices}" in spec.doc), name
        assert p.description() and "{" not in p.description(), name
        if p.change == RUN_TIME:
            assert not p.read_only
        if p.namespaced:  # the file's comment names the base name the schema holds
            assert p.kind is str and p.read_only and f"{name} (default {p.namespaced}" in text
    assert [n for n, p in NODE_PARAMETERS.items() if p.change == WHEN_USED] == ["record.path"]


def test_no_default_of_the_node_or_the_servo_is_written_in_code():
    """The servo and settings dataclasses carry no defaults; the offline runs' limits are the
    node's, from config/feed_axis.yaml."""
    for cls in (ServoLimits, ProfileLimits, Settings, Structure):
        for f in dataclasses.fields(cls):
            assert f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING, (
                f"{cls.__name__}.{f.name} has a default outside config/feed_axis.yaml"
            )
    node = node_defaults()
    offline = default_limits(build_params(read_yaml(REPO_CONFIG)))
    assert offline.profile == default_profile() == runtime_settings(node).profile
    assert (offline.max_speed, offline.max_acceleration) == (
        node["limits.max_speed"],
        node["limits.max_acceleration"],
    )
    assert offline.command_timeout == 0.0  # an offline run holds its command


@pytest.mark.parametrize(
    "kw, words",
    [
        ({"value": 3.0, "lo": 0.0, "hi": 2.0, "unit": "m/s"}, ["v = 3 m/s", "[0, 2] m/s"]),
        ({"value": 0.0, "lo": 0.0, "lo_open": True}, ["v = 0", "(0, inf]"]),
        ({"value": "x", "parse_text": True}, ["v: expected a number", "'x'"]),
        ({"value": True}, ["expected a number"]),
        ({"value": 2.5, "whole": True}, ["whole number", "2.5"]),
        ({"value": math.inf}, ["not finite"]),
    ],
)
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
    base = {
        "name": "s",
        "kind": "time_history",
        "load": {"amplitude": 100.0, "omega": 50.0},
        "time_history": {"duration": 0.01},
    }
    for key, value in (("rpm", 600), ("feed_mm_min", 9600), ("feed_m_s", 0.16)):
        scenario = build_scenario(scenario_from_mapping({key: value}), {})
        study = study_from_mapping({**base, "axis": {key: value}})
        assert scenario.feed_velocity == pytest.approx(0.16)
        assert study.cases[0].axis.feed_velocity == pytest.approx(0.16)
        assert checked_feed(key, key, value, lead) == pytest.approx(0.16)
    old = study_from_mapping({**base, "axis": {"screw_speed_rpm": 600}})
    assert old.cases[0].axis.feed_velocity == feed_from_rpm(600, lead)
    with pytest.raises(StudyError, match="axis: give one of"):
        study_from_mapping({**base, "axis": {"rpm": 600, "feed_mm_min": 100}})
    # each feed key is checked in its own unit (a screw speed is no feed velocity)
    with pytest.raises(
        StudyError,
        match=r"axis\.feed_mm_min = 200000 mm/min is out of range "
        r"\[-120000, 120000\] mm/min",
    ):
        study_from_mapping({**base, "axis": {"feed_mm_min": 200000}})
    with pytest.raises(
        StudyError,
        match=r"axis\.rpm = 7000 1/min is out of range "
        r"\[-6000, 6000\] 1/min",
    ):
        study_from_mapping({**base, "axis": {"rpm": 7000}})
    # a screw speed in range on a long lead is still too fast a feed: said as what it is
    with pytest.raises(
        StudyError,
        match=r"axis\.rpm = 6000 1/min at geometry\.lead = 0\.05 m "
        r"is a feed velocity of 5 m/s, out of range \[-2, 2\]",
    ):
        study_from_mapping({**base, "model": {"geometry": {"lead": 0.05}}, "axis": {"rpm": 6000}})
