# SPDX-License-Identifier: Apache-2.0
"""The feed_axis node's ROS parameters: the descriptions of node_settings.py (the one schema of
the node's parameters; defaults from config/feed_axis.yaml) turned into declarations with
descriptors (description with units, ranges, read-only where structural), and the check a
parameter callback applies to changes.

Structural parameters (rates, frames, the model tree, the backend) are read-only: they fix the
session. Run-time ones (node_settings.RUNTIME: speed_factor, the servo limits, the command
checks, the harmonic excitation, the IMU's gravity) can change while the node runs; the proposed
set is checked as a whole by :func:`settings.runtime_settings`, whose reason names the parameter.

The model parameter tree (params.py) comes from ``model_params_file`` (empty = the shipped
config/ballscrew.yaml) and is exposed as read-only ``model.<group>.<key>`` parameters, so
``-p model.integrator.dt:=1e-5`` or a params file overrides a single key.
"""

from __future__ import annotations

import json
from dataclasses import fields
from typing import Any

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ballscrew_ros.axis.settings import runtime_settings
from ballscrew_ros.node_settings import (
    MODEL_PREFIX,
    NODE_PARAMETERS,
    RUNTIME,
    TYPE_WORDS,
    NodeParameter,
    check_parameter,
    node_defaults,
)
from ballscrew_ros.params import ModelParams, ParameterError, check_typed, load_params, to_dict
from ballscrew_ros.schema import Spec, field_spec, field_types


def _with_range(d: ParameterDescriptor, kind: type, spec: Spec) -> ParameterDescriptor:
    """``d`` with the range of a float or int ``spec`` (rcl checks it before the package's own
    check, which also refuses an open end such as lead > 0) and the words of a choice."""
    lo, hi = spec.lo, spec.hi
    if spec.zero_off:  # rcl checks the range first: it must let 0 (off) through
        lo = 0.0
    if kind is float and lo is not None and hi is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi))]
    elif kind is int and lo is not None and hi is not None:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi))]
    if spec.choices:
        d.additional_constraints = f"one of {' | '.join(spec.choices)}"
    return d


def descriptor(p: NodeParameter) -> ParameterDescriptor:
    """The ROS descriptor of a described parameter: its description (with the unit), read-only
    unless it may change, and the range of a number."""
    return _with_range(
        ParameterDescriptor(description=p.description(), read_only=p.read_only), p.kind, p.spec
    )


def model_descriptors(params: ModelParams) -> dict[str, tuple[Any, ParameterDescriptor]]:
    """``model.<group>.<key>`` → (its value in ``params``, its read-only descriptor): the
    field's text, unit, range and choices from its Spec (params.py). Dynamically typed: an
    optional field (preload.interference) may be unset, and a wrong type is refused by the
    model's own check, with its message."""
    out = {}
    for group, keys in to_dict(params).items():
        cls: type = type(getattr(params, group))
        kinds = field_types(cls)
        for f in fields(cls):
            spec = field_spec(f)
            unit = f" [{spec.unit}]" if spec.unit else ""
            text = f"{spec.doc or f.name}{unit}; see config/ballscrew.yaml"
            d = ParameterDescriptor(description=text, read_only=True, dynamic_typing=True)
            out[f"{MODEL_PREFIX}{group}.{f.name}"] = (
                keys[f.name],
                _with_range(d, kinds[f.name][0], spec),
            )
    return out


def namespaced(name: str, namespace: str) -> str:
    """``name`` under ``namespace`` the way tf prefixes do it: '/x_axis' → 'x_axis/name'."""
    prefix = namespace.strip("/")
    return f"{prefix}/{name}" if prefix else name


def declare_node_parameters(node: Node) -> dict[str, Any]:
    """Declare the node's parameters; their values by name. Two axes in two namespaces get
    different frames and joint names by default."""
    defaults = node_defaults()
    for name, p in NODE_PARAMETERS.items():
        default = defaults[name]
        if p.namespaced:
            default = namespaced(default, node.get_namespace())
        node.declare_parameter(name, default, descriptor(p))
    return {name: node.get_parameter(name).value for name in NODE_PARAMETERS}


def declare_model_parameters(node: Node, path: str) -> ModelParams:
    """Declare ``model.<group>.<key>`` (read-only; defaults from ``path`` or the shipped file)
    and build the model parameters with the values given to the node. Raises ParameterError."""
    base = load_params(path or None)
    overrides = {}
    for name, (default, d) in model_descriptors(base).items():
        node.declare_parameter(name, default, d)
        value = node.get_parameter(name).value
        if value != default:
            overrides[name.removeprefix(MODEL_PREFIX)] = value
    return load_params(path or None, overrides) if overrides else base


def parameter_values(node: Node) -> dict[str, Any]:
    """Every parameter of the node by name (for recording)."""
    return {name: p.value for name, p in sorted(node.get_parameters_by_prefix("").items())}


def validate_change(node: Node, changes: list[Parameter[Any]]) -> str:
    """The reason a proposed change is refused, or '' when it is fine."""
    values = {name: node.get_parameter(name).value for name in RUNTIME}
    try:
        for p in changes:
            if p.name in values:
                values[p.name] = p.value
            elif p.name in NODE_PARAMETERS:
                check_parameter(p.name, p.value)
        runtime_settings(values)
    except (ValueError, TypeError, ParameterError) as exc:
        return str(exc)
    return ""


def check_overrides(ros_args: list[str]) -> list[str]:
    """``-p name:=value`` of the node's own parameters checked against their declared type
    before rcl sees them: rcl silently drops a value whose type differs from the one in the
    params file loaded first (``-p speed_factor:=banana`` would run at 1.0). An integer for a
    floating-point parameter is written as a float, any value of a string parameter as a quoted
    string (``record.path:=`` is ''); any other mismatch is a ParameterError. A ``model.*`` value
    is checked against its field's Spec, so the message says the unit and the open ends that
    rcl's range cannot."""
    out = list(ros_args)
    for i, arg in enumerate(out[:-1]):
        if arg not in ("-p", "--param") or ":=" not in out[i + 1]:
            continue
        name, text = out[i + 1].split(":=", 1)
        name = name.rsplit(":", 1)[-1]  # node:name:=value
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        if name.startswith(MODEL_PREFIX):
            try:  # a text spells a number as rcl reads it: 1e-5, which YAML 1.1 leaves a text
                check_typed({name.removeprefix(MODEL_PREFIX): _number_text(value)}, MODEL_PREFIX)
            except ParameterError as exc:
                raise ParameterError(f"-p {name}:={text}: {exc}") from None
            if isinstance(value, list):  # rcl refuses [0, 2.5]: one type, a double array
                out[i + 1] = f"{out[i + 1].split(':=', 1)[0]}:={[float(x) for x in value]!r}"
        if name not in NODE_PARAMETERS:
            continue
        kind = NODE_PARAMETERS[name].kind
        if kind is str and not isinstance(value, str):
            out[i + 1] = f"{out[i + 1].split(':=', 1)[0]}:={json.dumps(text)}"  # '' or '123'
        elif kind is float and type(value) is int:
            out[i + 1] = f"{out[i + 1].split(':=', 1)[0]}:={float(value)!r}"
        elif (
            kind is list and isinstance(value, list) and all(type(x) in (int, float) for x in value)
        ):
            out[i + 1] = f"{out[i + 1].split(':=', 1)[0]}:={[float(x) for x in value]!r}"
        elif type(value) is not kind:
            raise ParameterError(
                f"-p {name}:={text}: expected {TYPE_WORDS[kind]}, "
                f"got {type(value).__name__} {value!r}"
            )
    return out


def _number_text(value: Any) -> Any:
    """A text that spells a number, as that number (rcl reads ``1e-5`` as a double)."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            pass
    return value
