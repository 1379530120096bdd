# SPDX-License-Identifier: Apache-2.0
"""The ``model.*`` node parameters carry their unit, range, text and choices from the model
schema (params.py Specs): the pure function that builds the descriptors, and the descriptors an
rclpy node declares with it (its own process, domain offset 39)."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import pytest
from domains import domain

from ballscrew_ros.params import GROUPS, default_params
from ballscrew_ros.ros.environment import local_ros_env
from ballscrew_ros.ros.parameters import check_overrides, model_descriptors
from ballscrew_ros.schema import field_spec, field_types

DOMAIN = domain(39)


def test_every_model_parameter_has_its_specs_text_unit_and_range():
    descriptors = model_descriptors(default_params())
    assert len(descriptors) == sum(len(dataclasses.fields(c)) for c in GROUPS.values())
    for group, cls in GROUPS.items():
        kinds = field_types(cls)
        for f in dataclasses.fields(cls):
            default, d = descriptors[f"model.{group}.{f.name}"]
            spec, kind = field_spec(f), kinds[f.name][0]
            assert d.read_only and d.dynamic_typing
            assert default == getattr(getattr(default_params(), group), f.name)
            assert d.description.startswith(spec.doc or f.name)
            if spec.unit:
                assert f"[{spec.unit}]" in d.description, f.name
            ranged = spec.lo is not None and spec.hi is not None
            if kind is float and ranged:
                (r,) = d.floating_point_range
                assert (r.from_value, r.to_value) == (spec.lo, spec.hi), f.name
            elif kind is int and ranged:
                (r,) = d.integer_range
                assert (r.from_value, r.to_value) == (spec.lo, spec.hi), f.name
            else:
                assert not d.floating_point_range and not d.integer_range, f.name
            assert bool(spec.choices) == bool(d.additional_constraints), f.name


def test_a_few_descriptors_read_as_the_schema_says():
    descriptors = model_descriptors(default_params())
    _, lead = descriptors["model.geometry.lead"]
    assert lead.description == "P_h [m]; see config/ballscrew.yaml"
    assert (lead.floating_point_range[0].from_value, lead.floating_point_range[0].to_value) == (
        0.0,
        pytest.approx(0.2, rel=1e-12),
    )
    _, balls = descriptors["model.geometry.balls_per_section"]
    assert (balls.integer_range[0].from_value, balls.integer_range[0].to_value) == (1, 2000)
    _, hertz = descriptors["model.contact.hertz_method"]
    assert hertz.additional_constraints == "one of exact | hamrock_brewe"
    default, interference = descriptors["model.preload.interference"]
    assert default is None and interference.floating_point_range[0].to_value == 1e-4


SCRIPT = r"""
import json, sys
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from ballscrew_ros.ros.parameters import declare_model_parameters

rclpy.init(args=["--ros-args", *sys.argv[1:]])
node = Node("descriptors")
try:
    params = declare_model_parameters(node, "")
except InvalidParameterValueException as exc:
    print(json.dumps({"refused": str(exc)}), flush=True)
else:
    out = {}
    for name in ("model.geometry.lead", "model.integrator.max_iterations",
                 "model.shaft.support"):
        (d,) = node.describe_parameters([name])
        out[name] = {"description": d.description, "read_only": d.read_only,
                     "float": [[r.from_value, r.to_value] for r in d.floating_point_range],
                     "int": [[r.from_value, r.to_value] for r in d.integer_range],
                     "constraints": d.additional_constraints}
    out["lead"] = params.geometry.lead
    print(json.dumps(out), flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def _declare(*ros_args: str) -> dict:
    run = subprocess.run(
        [sys.executable, "-c", SCRIPT, *ros_args],
        env=local_ros_env(DOMAIN),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_a_node_declares_the_model_parameters_with_their_descriptors():
    got = _declare("-p", "model.geometry.lead:=0.02")
    lead = got["model.geometry.lead"]
    assert lead["description"] == "P_h [m]; see config/ballscrew.yaml" and lead["read_only"]
    assert lead["float"] == [[0.0, pytest.approx(0.2, rel=1e-12)]] and not lead["int"]
    assert got["model.integrator.max_iterations"]["int"] == [[1, 1000]]
    assert (
        got["model.shaft.support"]["constraints"]
        == "one of fixed_pinned | pinned_pinned | fixed_free"
    )
    assert got["lead"] == pytest.approx(0.02, rel=1e-12)  # the -p value reaches the model


def test_rcl_refuses_a_model_value_outside_the_declared_range_naming_it():
    got = _declare("-p", "model.geometry.lead:=5.0")
    assert "model.geometry.lead" in got["refused"], got


@pytest.mark.parametrize(
    "arg, words",
    [
        (
            "model.geometry.lead:=5.0",
            "-p model.geometry.lead:=5.0: model.geometry.lead = 5 m is out of range (0, 0.2] m",
        ),
        ("model.geometry.lead:=0.0", "model.geometry.lead = 0 m is out of range (0, 0.2] m"),
        ("model.shaft.deformable:=yes_please", "model.shaft.deformable: expected true or false"),
        ("model.geometry.bogus:=1", "model.geometry.bogus: unknown parameter (known: "),
        ("model.bogus.lead:=1", "model.bogus: unknown parameter group"),
    ],
)
def test_a_model_override_is_checked_by_its_spec_before_rcl_sees_it(arg, words):
    with pytest.raises(ValueError) as err:
        check_overrides(["--ros-args", "-p", arg])
    assert words in str(err.value)


def test_a_model_override_in_range_passes_unchanged():
    args = [
        "--ros-args",
        "-p",
        "model.integrator.dt:=1e-5",
        "-p",
        "model.shaft.support:=fixed_free",
    ]
    assert check_overrides(args) == args
