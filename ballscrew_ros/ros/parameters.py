# SPDX-License-Identifier: Apache-2.0
"""The feed_axis node's ROS parameters: declarations with descriptors (description with units,
ranges, read-only where structural) and the check a parameter callback applies to changes.

Structural parameters (rates, frames, the model tree, the backend) are read-only: they fix the
session. Run-time ones (settings.RUNTIME: speed_factor, the servo limits, the command checks,
the harmonic excitation, the IMU's gravity) can change while the node runs; the proposed set is
checked as a whole by :func:`settings.runtime_settings`, whose reason names the parameter.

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

from ballscrew_ros.params import ModelParams, ParameterError, load_params, to_dict
from ballscrew_ros.ros.settings import RUNTIME, runtime_settings


def _float(lo: float, hi: float, text: str, read_only: bool = False) -> ParameterDescriptor:
    return ParameterDescriptor(
        description=text, read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi)])


def _int(lo: int, hi: int, text: str, read_only: bool = True) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, read_only=read_only,
                               integer_range=[IntegerRange(from_value=lo, to_value=hi)])


def _plain(text: str, read_only: bool) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, read_only=read_only)


RO = True   # read-only: fixed at start
#: name → (default, descriptor); the node's parameters other than ``model.*``.
NODE_PARAMETERS: dict[str, tuple[Any, ParameterDescriptor]] = {
    "publish_rate": (1000, _int(1, 20000, "imu, accel, deflection = model output rate [Hz]")),
    "pose_rate": (100, _int(1, 20000, "pose, joint_states, contact [Hz]; divides publish_rate")),
    "publish_clock": (False, _plain("publish /clock (model time)", RO)),
    "cmd_vel_stamped": (True, _plain("cmd_vel is TwistStamped (false: Twist)", RO)),
    "start_position": (0.5, _float(0.001, 0.999, "nut position ξ = z_nut/L at start [-]", RO)),
    "fixed_position": (False, _plain("hold ξ constant however far the nut travels", RO)),
    "backend": ("auto", _plain("integrator backend: auto | fast | reference", RO)),
    "frame_id": ("feed_axis_base", _plain("axis base frame: pose, accel, commands", RO)),
    "imu_frame_id": ("accelerometer", _plain("frame of the accelerometer (nut end face)", RO)),
    "joint_name": ("feed_axis_joint", _plain("the prismatic joint in joint_states", RO)),
    "diagnostics_period": (1.0, _float(0.1, 60.0, "/diagnostics period [s, wall clock]", RO)),
    "speed_factor": (1.0, _float(0.0, 1000.0, "model time per wall time; 0 = at once [-]")),
    "limits.max_speed": (0.5, _float(1e-6, 10.0, "feed speed limit [m/s]")),
    "limits.max_acceleration": (5.0, _float(1e-6, 1000.0, "feed acceleration limit [m/s^2]")),
    "servo.max_velocity": (0.25, _float(
        1e-6, 10.0, "planned motion, rapids [m/s]; capped at limits.max_speed")),
    "servo.max_acceleration": (2.5, _float(
        1e-6, 1000.0, "planned motion [m/s^2]; capped at limits.max_acceleration")),
    "servo.max_jerk": (100.0, _float(1e-3, 1e6, "planned motion jerk [m/s^3]")),
    "limits.max_force": (20000.0, _float(0.0, 1e6, "largest accepted force component [N]")),
    "command_timeout": (0.5, _float(
        0.0, 3600.0, "ramp to 0 without a fresh cmd_vel [s model time]; 0 = off")),
    "command_max_age": (1.0, _float(
        0.0, 1e9, "reject commands stamped further than this from now [s]; 0 = off")),
    "max_lag": (0.1, _float(
        0.0, 60.0, "wall time the pacing may fall behind before it stops catching up [s]")),
    "excitation.amplitude": ([0.0, 0.0, 0.0], _plain(
        "harmonic force amplitude on the worktable x, y, z [N]", False)),
    "excitation.frequency": (0.0, _float(0.0, 20000.0, "harmonic force frequency f [Hz], ω=2πf")),
    "imu.gravity": ([0.0, 0.0, 0.0], _plain(
        "added to the IMU reading (piezo: 0) x, y, z [m/s^2]", False)),
    "record.path": ("", _plain("bag directory to record to (must not exist); empty = off", False)),
    "record.flush_period": (1.0, _float(
        0.01, 60.0, "bag flush period: at most this much is lost on a kill [s]", RO)),
    "axis.gravity_axial": (0.0, _float(
        -20.0, 20.0, "gravity along the screw axis z [m/s^2]: the table weight m·g_z is an "
        "axial load; 0 = horizontal axis, -9.80665 = vertical, z up", RO)),
    "foxglove.port": (0, _int(0, 65535, "Foxglove WebSocket live view port (e.g. 8765); 0 = off")),
    "foxglove.address": ("127.0.0.1", _plain(
        "address the live view binds to (127.0.0.1: this machine only)", RO)),
    "model_params_file": ("", _plain(
        "model parameter YAML (partial tree); empty = shipped defaults", RO)),
}


#: frames and joint whose default is prefixed with the node's namespace (/x_axis → x_axis/...)
NAMESPACED = ("frame_id", "imu_frame_id", "joint_name")


def namespaced(name: str, namespace: str) -> str:
    """``name`` under ``namespace`` the way tf prefixes do it: '/x_axis' → 'x_axis/name'."""
    prefix = namespace.strip("/")
    return f"{prefix}/{name}" if prefix else name


def declare_node_parameters(node: Node) -> dict[str, Any]:
    """Declare the node's parameters; their values by name. Two axes in two namespaces get
    different frames and joint names by default."""
    for name, (default, descriptor) in NODE_PARAMETERS.items():
        if name in NAMESPACED:
            default = namespaced(default, node.get_namespace())
        node.declare_parameter(name, default, descriptor)
    return {name: node.get_parameter(name).value for name in NODE_PARAMETERS}


def declare_model_parameters(node: Node, path: str) -> ModelParams:
    """Declare ``model.<group>.<key>`` (read-only; defaults from ``path`` or the shipped file)
    and build the model parameters with the values given to the node. Raises ParameterError."""
    base = load_params(path or None)
    overrides = {}
    for group, keys in to_dict(base).items():
        meta = {f.name: f.metadata for f in fields(getattr(base, group))}
        for key, default in keys.items():
            m = meta[key]
            unit = f" [{m['unit']}]" if m.get("unit") else ""
            text = f"{m.get('doc') or key}{unit}; see config/ballscrew.yaml"
            name = f"model.{group}.{key}"
            node.declare_parameter(name, default, ParameterDescriptor(
                description=text, read_only=True, dynamic_typing=True))
            value = node.get_parameter(name).value
            if value != default:
                overrides[f"{group}.{key}"] = value
    return load_params(path or None, overrides) if overrides else base


def parameter_values(node: Node) -> dict[str, Any]:
    """Every parameter of the node by name (for recording)."""
    return {name: p.value for name, p in
            sorted(node.get_parameters_by_prefix("").items())}


def validate_change(node: Node, changes: list[Parameter]) -> str:
    """The reason a proposed change is refused, or '' when it is fine."""
    values = {name: node.get_parameter(name).value for name in RUNTIME}
    for p in changes:
        if p.name in values:
            values[p.name] = p.value
        if p.name == "record.path" and not isinstance(p.value, str):
            return "record.path: expected a string"
    try:
        runtime_settings(values)
    except (ValueError, TypeError, ParameterError) as exc:
        return str(exc)
    return ""


def check_overrides(ros_args: list[str]) -> list[str]:
    """``-p name:=value`` of the node's own parameters checked against their declared type
    before rcl sees them: rcl silently drops a value whose type differs from the one in the
    params file loaded first (``-p speed_factor:=banana`` would run at 1.0). An integer for a
    floating-point parameter is written as a float, any value of a string parameter as a quoted
    string (``record.path:=`` is ''); any other mismatch is a ValueError."""
    out = list(ros_args)
    for i, arg in enumerate(out[:-1]):
        if arg not in ("-p", "--param") or ":=" not in out[i + 1]:
            continue
        name, text = out[i + 1].split(":=", 1)
        name = name.rsplit(":", 1)[-1]   # node:name:=value
        if name not in NODE_PARAMETERS:
            continue
        default = NODE_PARAMETERS[name][0]
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        if isinstance(default, str) and not isinstance(value, str):
            out[i + 1] = f"{out[i + 1].split(':=', 1)[0]}:={json.dumps(text)}"  # '' or '123'
        elif isinstance(default, float) and type(value) is int:
            out[i + 1] = f"{out[i + 1].split(':=', 1)[0]}:={float(value)!r}"
        elif isinstance(default, list) and isinstance(value, list) and all(
                type(x) in (int, float) for x in value):
            out[i + 1] = f"{out[i + 1].split(':=', 1)[0]}:={[float(x) for x in value]!r}"
        elif type(value) is not type(default):
            raise ValueError(f"-p {name}:={text}: expected {_TYPE_WORDS[type(default)]}, "
                             f"got {type(value).__name__} {value!r}")
    return out


_TYPE_WORDS = {bool: "true or false", int: "an integer", float: "a number",
               str: "a string", list: "a list of numbers [x, y, z]"}
