# SPDX-License-Identifier: Apache-2.0
"""The feed_axis node's parameters in the schema layer, without ROS.

Each parameter is described once here (:data:`NODE_PARAMETERS`: type, range, unit,
description, when it may change, whether its default takes the node's namespace); its default
value is written once, in the shipped ``config/feed_axis.yaml`` (the node's params file, loaded
by default), and read from there by :func:`node_defaults`. ros/parameters.py turns the
descriptions into ParameterDescriptors, axis/settings.py checks values with them, and the offline
runs (Session, ballscrew-sim, ballscrew-program) take their servo limits from the same defaults
(:func:`default_profile`, session.default_limits), or with ``--node-params FILE`` from a user's
params file read as the node reads it (:func:`read_node_file`).

Two exceptions, both by design:

- ``model.*`` in feed_axis.yaml are overrides of the model tree (params.py; its defaults are
  config/ballscrew.yaml): checked here against that schema, declared by ros/parameters.py.
- The frames and the joint (``namespaced``) default to a base name under the node's namespace
  (/x_axis → x_axis/feed_axis_base). A value in a params file is a value the user chose, never
  prefixed, so the shipped file cannot hold them: their base names are written here, and the
  file's comment names them (test/test_schema.py checks that the two agree).
"""

from __future__ import annotations

import copy
import functools
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ballscrew_ros.axis.cascade import FEEDBACKS, CascadeSettings
from ballscrew_ros.params import ModelParams, ParameterError, check_typed, load_params
from ballscrew_ros.schema import Spec, check_value
from ballscrew_ros.servo import ProfileLimits
from ballscrew_ros.solvers.backend import BACKENDS
from ballscrew_ros.yaml_io import YamlInputError, read_yaml_file

NODE_CONFIG = Path(__file__).resolve().parent / "config" / "feed_axis.yaml"
#: the node's name (its full name: /feed_axis, or /x_axis/feed_axis under -r __ns:=/x_axis)
NODE_NAME = "feed_axis"
#: the section of a ROS params file that applies to every node
ALL_NODES = "/**"
PARAMETERS_KEY = "ros__parameters"
ROS_SECTION = (ALL_NODES, PARAMETERS_KEY)
MODEL_PREFIX = "model."

#: when a parameter may change: fixed at the start (read-only); a run-time setting (checked as a
#: whole by axis/settings.runtime_settings); or read when it is used (record.path, by
#: ~/record/start)
FIXED, RUN_TIME, WHEN_USED = "fixed", "run-time", "when used"


@dataclass(frozen=True)
class NodeParameter:
    """One node parameter: its type (bool, int, float, str; list = three floats x, y, z), its
    Spec (range, unit; ``doc`` is the description, with ``{unit}`` where the unit goes and
    ``{choices}`` for the allowed words), when it may change, and for a frame or joint name the
    base name its default puts under the node's namespace."""

    kind: type
    spec: Spec
    change: str = FIXED
    namespaced: str = ""

    @property
    def read_only(self) -> bool:
        return self.change == FIXED

    def description(self) -> str:
        return self.spec.doc.format(unit=self.spec.unit, choices=" | ".join(self.spec.choices))


def _p(
    kind: type,
    doc: str,
    lo: float | None = None,
    hi: float | None = None,
    *,
    unit: str = "",
    change: str = FIXED,
    choices: tuple[str, ...] = (),
    namespaced: str = "",
    zero_off: bool = False,
) -> NodeParameter:
    return NodeParameter(
        kind,
        Spec(lo, hi, choices=choices, unit=unit, doc=doc, zero_off=zero_off),
        change,
        namespaced,
    )


#: every parameter of the node but ``model.*``, by name (declared in this order)
NODE_PARAMETERS: dict[str, NodeParameter] = {
    "publish_rate": _p(
        int, "imu, accel, deflection = model output rate [{unit}]", 1, 20000, unit="Hz"
    ),
    "pose_rate": _p(
        int, "pose, joint_states, contact [{unit}]; divides publish_rate", 1, 20000, unit="Hz"
    ),
    "publish_clock": _p(bool, "publish /clock (model time)"),
    "cmd_vel_stamped": _p(bool, "cmd_vel is TwistStamped (false: Twist)"),
    "start_position": _p(float, "nut position ξ = z_nut/L at start [-]", 0.001, 0.999),
    "fixed_position": _p(bool, "hold ξ constant however far the nut travels"),
    "backend": _p(str, "integrator backend: {choices}", choices=BACKENDS),
    "frame_id": _p(str, "axis base frame: pose, accel, commands", namespaced="feed_axis_base"),
    "imu_frame_id": _p(
        str, "frame of the accelerometer (nut end face)", namespaced="accelerometer"
    ),
    "joint_name": _p(str, "the prismatic joint in joint_states", namespaced="feed_axis_joint"),
    "motor_joint_name": _p(
        str,
        "the motor's revolute joint in joint_states (rad, rad/s, effort "
        "= motor torque N m; drive.model = servo)",
        namespaced="feed_axis_motor_joint",
    ),
    "diagnostics_period": _p(
        float, "/diagnostics period [{unit}, wall clock]", 0.1, 60.0, unit="s"
    ),
    # run-time ranges are what a working axis can live with (issue 23): below them a command
    # is stale or timed out before it arrives, or a period lasts for ever
    "speed_factor": _p(
        float,
        "model time per wall time, 0.01-1000; 0 = at once [-]",
        0.01,
        1000.0,
        change=RUN_TIME,
        zero_off=True,
    ),
    "limits.max_speed": _p(
        float, "feed speed limit [{unit}]", 1e-6, 10.0, unit="m/s", change=RUN_TIME
    ),
    "limits.max_acceleration": _p(
        float, "feed acceleration limit [{unit}]", 1e-6, 1000.0, unit="m/s^2", change=RUN_TIME
    ),
    "servo.max_velocity": _p(
        float,
        "planned motion, rapids [{unit}]; capped at limits.max_speed",
        1e-6,
        10.0,
        unit="m/s",
        change=RUN_TIME,
    ),
    "servo.max_acceleration": _p(
        float,
        "planned motion [{unit}]; capped at limits.max_acceleration",
        1e-6,
        1000.0,
        unit="m/s^2",
        change=RUN_TIME,
    ),
    "servo.max_jerk": _p(
        float, "planned motion jerk [{unit}]", 1e-3, 1e6, unit="m/s^3", change=RUN_TIME
    ),
    # the drive's cascade servo (drive.model = servo; axis/cascade.py): fixed at the start
    "servo.kv": _p(
        float, "position loop gain K_v [{unit}] (16.67 = 1 (m/min)/mm)", 0.01, 1000.0, unit="1/s"
    ),
    "servo.velocity_gain": _p(
        float, "velocity loop proportional gain K_p [{unit}]", 1e-6, 1e4, unit="N m s/rad"
    ),
    "servo.velocity_integral_time": _p(
        float,
        "velocity loop integral time T_i [{unit}]; 0 = no integral action",
        0.0,
        10.0,
        unit="s",
    ),
    "servo.current_loop_bandwidth": _p(
        float, "torque (current) loop bandwidth, a first-order lag [{unit}]", 1.0, 1e5, unit="Hz"
    ),
    "servo.velocity_feedforward": _p(
        float, "velocity feedforward of the position loop (0-1)", 0.0, 1.0
    ),
    "servo.acceleration_feedforward": _p(float, "torque feedforward J_total a/p (0-1)", 0.0, 1.0),
    "servo.feedback": _p(
        str, "position feedback: {choices} (semi-closed | full-closed loop)", choices=FEEDBACKS
    ),
    "servo.cycle": _p(
        float,
        "drive sample time [{unit}]; a multiple of model.integrator.dt dividing the output period",
        1e-6,
        0.01,
        unit="s",
    ),
    "servo.stream_stop_after": _p(
        float,
        "joint_commands position stream (servo mode): the most missing "
        "intervals the playout buffer bridges before a smooth stop on the newest sample",
        0.0,
        100.0,
    ),
    "limits.max_force": _p(
        float,
        "largest accepted force component [{unit}]; in servo mode "
        "an axial load beyond the drive's holding force "
        "drive.torque_limit / (P_h/2π) is refused too",
        1.0,
        1e6,
        unit="N",
        change=RUN_TIME,
    ),
    "command_timeout": _p(
        float,
        "ramp to 0 without a fresh cmd_vel [{unit} model time], 0.01-3600; 0 = off",
        0.01,
        3600.0,
        unit="s",
        change=RUN_TIME,
        zero_off=True,
    ),
    "command_max_age": _p(
        float,
        "reject commands stamped further than this from now [{unit}], 0.01-1e9; 0 = off",
        0.01,
        1e9,
        unit="s",
        change=RUN_TIME,
        zero_off=True,
    ),
    "thread_priority": _p(
        int,
        "SCHED_FIFO priority of the simulation thread, as ros2_control's thread_priority; "
        "0 = normal scheduling. Needs CAP_SYS_NICE or an rtprio limit (else one warning and "
        "normal scheduling); a model slower than real time, or speed_factor 0, then holds a "
        "core at that priority",
        0,
        99,
    ),
    "max_lag": _p(
        float,
        "wall time the pacing may fall behind before it stops catching up [{unit}]",
        0.001,
        60.0,
        unit="s",
        change=RUN_TIME,
    ),
    "excitation.amplitude": _p(
        list,
        "harmonic force amplitude on the worktable x, y, z [{unit}]",
        unit="N",
        change=RUN_TIME,
    ),
    "excitation.frequency": _p(
        float,
        "harmonic force frequency f [{unit}], ω=2πf",
        0.0,
        20000.0,
        unit="Hz",
        change=RUN_TIME,
    ),
    "imu.gravity": _p(
        list,
        "added to the IMU reading (piezo: 0) x, y, z [{unit}]",
        -100.0,
        100.0,
        unit="m/s^2",
        change=RUN_TIME,
    ),
    "record.path": _p(
        str, "bag directory to record to (must not exist); empty = off", change=WHEN_USED
    ),
    "record.flush_period": _p(
        float,
        "bag flush period: at most this much is lost on a kill [{unit}]",
        0.01,
        60.0,
        unit="s",
    ),
    "axis.gravity_axial": _p(
        float,
        "gravity along the screw axis z [{unit}]: the table weight m·g_z is an axial load; "
        "0 = horizontal axis, -9.80665 = vertical, z up",
        -20.0,
        20.0,
        unit="m/s^2",
    ),
    "foxglove.port": _p(int, "Foxglove WebSocket live view port (e.g. 8765); 0 = off", 0, 65535),
    "foxglove.address": _p(str, "address the live view binds to (127.0.0.1: this machine only)"),
    "model_params_file": _p(str, "model parameter YAML (partial tree); empty = shipped defaults"),
}

#: the servo.* names of the cascade servo (CascadeSettings' fields)
CASCADE_KEYS = (
    "kv",
    "velocity_gain",
    "velocity_integral_time",
    "current_loop_bandwidth",
    "velocity_feedforward",
    "acceleration_feedforward",
    "feedback",
    "cycle",
)

#: parameters that may change while the node runs, as one checked set of settings
RUNTIME = tuple(name for name, p in NODE_PARAMETERS.items() if p.change == RUN_TIME)
#: what each type is called in a message
TYPE_WORDS = {
    bool: "true or false",
    int: "an integer",
    float: "a number",
    str: "a string",
    list: "a list of numbers [x, y, z]",
}


def check_parameter(name: str, value: Any, error: type[ValueError] = ParameterError) -> Any:
    """``value`` of the parameter ``name`` checked against its description (type, range,
    choices) with the schema's checker; ``error`` names the parameter, value and range."""
    p = NODE_PARAMETERS[name]
    return check_value(name, p.kind, p.spec, value, error, parse_text=False)


def has_yaml_type(kind: type, value: Any) -> bool:
    """Whether a value read from YAML is of ``kind`` exactly, as rcl types it: rcl reads the
    params file too and refuses an integer for a floating-point parameter (and 1 for true)."""
    if kind is list:
        return type(value) is list and len(value) == 3 and all(type(x) is float for x in value)
    return type(value) is kind


def ros_parameters(tree: Any, source: str) -> dict[str, Any]:
    """The dotted names and values of a params file's ``/**: ros__parameters:`` section."""
    section = tree
    for key in ROS_SECTION:
        if not isinstance(section, Mapping) or not isinstance(section.get(key), Mapping):
            raise ParameterError(f"{source}: expected a '/**: ros__parameters:' mapping")
        section = section[key]
    return _dotted(section, "")


def _dotted(tree: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, Mapping):
            out.update(_dotted(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def read_node_defaults(path: str | Path = NODE_CONFIG) -> dict[str, Any]:
    """The node's defaults from the params file ``path``: every described parameter but the
    namespaced ones, each of its exact type and in range; ``model.*`` keys of the model tree
    with values it accepts; nothing else. The namespaced ones take their base name.
    ParameterError names the file and the key."""
    return _node_defaults(_read_values(path), path)


def _read_values(path: str | Path) -> dict[str, Any]:
    """A params file's values by ROS parameter name; ParameterError if it cannot be read."""
    try:
        return ros_parameters(read_yaml_file(path), str(path))
    except YamlInputError as exc:
        raise ParameterError(str(exc)) from None


def _node_defaults(values: Mapping[str, Any], path: str | Path) -> dict[str, Any]:
    """The checks and result of :func:`read_node_defaults` on the values read from ``path``."""
    _model_overrides(values, path)
    out: dict[str, Any] = {}
    for name, p in NODE_PARAMETERS.items():
        if p.namespaced:
            if name in values:
                raise ParameterError(
                    f"{path}: {name}: defaults to {p.namespaced!r} under the "
                    "node's namespace; a value here would not be prefixed"
                )
            out[name] = p.namespaced
            continue
        if name not in values:
            raise ParameterError(f"{path}: {name}: missing")
        out[name] = _file_value(name, values[name], path)
    _refuse_unknown(values, path)
    return out


def _file_value(name: str, value: Any, path: str | Path) -> Any:
    """A params file's value of the node parameter ``name`` checked as the node checks it: of
    the exact type rcl reads (else InvalidParameterTypeException), then its range and choices."""
    p = NODE_PARAMETERS[name]
    if not has_yaml_type(p.kind, value):
        raise ParameterError(
            f"{path}: {name}: expected {TYPE_WORDS[p.kind]} (YAML type "
            f"{p.kind.__name__}), got {type(value).__name__} {value!r}"
        )
    try:
        checked = check_parameter(name, value, ParameterError)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None
    return list(checked) if p.kind is list else checked  # the list rcl reads (DOUBLE_ARRAY)


def _refuse_unknown(values: Mapping[str, Any], path: str | Path) -> None:
    unknown = [k for k in values if k not in NODE_PARAMETERS and not k.startswith(MODEL_PREFIX)]
    if unknown:
        raise ParameterError(f"{path}: {unknown[0]}: not a parameter of the node")


def _model_overrides(values: Mapping[str, Any], path: str | Path) -> dict[str, Any]:
    """The ``model.*`` values of a params file as model overrides (group.key → value), checked
    against the model tree; ParameterError names the file and the key."""
    model = {
        k.removeprefix(MODEL_PREFIX): v for k, v in values.items() if k.startswith(MODEL_PREFIX)
    }
    try:  # names a key that is not the model's, or a value out of its range or of a type
        check_typed(model)  # other than the file writes (rcl reads "1690" as a string too)
        load_params(overrides=model)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {MODEL_PREFIX}{exc}") from None
    return model


def node_model_overrides() -> dict[str, Any]:
    """What the node changes in the model by default (the shipped config/feed_axis.yaml's
    ``model.*``, e.g. integrator.dt), as overrides for :func:`load_params`."""
    return _model_overrides(_shipped_values(), NODE_CONFIG)


@functools.cache
def _shipped_values() -> dict[str, Any]:
    return _read_values(NODE_CONFIG)


@functools.cache
def _shipped_defaults() -> dict[str, Any]:
    return _node_defaults(_shipped_values(), NODE_CONFIG)


def node_defaults() -> dict[str, Any]:
    """The node's default parameter values (the shipped config/feed_axis.yaml), by name: a
    copy, the file is read once."""
    return copy.deepcopy(_shipped_defaults())


def default_cascade(
    overrides: Mapping[str, Any] | None = None, values: Mapping[str, Any] | None = None
) -> CascadeSettings:
    """The node's cascade servo settings (servo.*) of the parameter values ``values`` (default
    the shipped ones), for offline runs too; ``overrides`` ``{"servo.kv": 30, …}`` (a --set
    value may be text) are checked like node parameters."""
    d = node_defaults() if values is None else values
    settings = {name: d[f"servo.{name}"] for name in CASCADE_KEYS}
    for dotted, value in (overrides or {}).items():
        name = dotted.removeprefix("servo.")
        if name not in CASCADE_KEYS:
            raise ParameterError(
                f"{dotted}: not a cascade servo setting (known: "
                f"{', '.join('servo.' + k for k in CASCADE_KEYS)})"
            )
        p = NODE_PARAMETERS[f"servo.{name}"]
        settings[name] = check_value(
            f"servo.{name}", p.kind, p.spec, value, ParameterError, parse_text=True
        )
    return CascadeSettings(**settings)


def node_cascade(values: Mapping[str, Any], params: ModelParams) -> CascadeSettings | None:
    """The cascade servo settings of a node's parameter values (servo.*) when its model runs
    drive.model = servo, else None: the node and a replay of its bag build the Session alike."""
    if params.drive.model != "servo":
        return None
    return default_cascade({f"servo.{k}": values[f"servo.{k}"] for k in CASCADE_KEYS})


def axial_weight(values: Mapping[str, Any], params: ModelParams) -> float:
    """The table's weight along the screw [N] of node parameter values: F_w = g_axial m_table
    (axis.gravity_axial; a vertical axis), a constant axial load on the commands' F_0."""
    return float(values["axis.gravity_axial"]) * params.geometry.table_mass


def drive_period(params: ModelParams, cascade: CascadeSettings | None) -> float:
    """The shortest output period an offline run can have: integrator.dt, in servo mode the
    drive's cycle (``cascade``, default the node's servo.cycle), which every output period holds
    whole."""
    if params.drive.model != "servo":
        return params.integrator.dt
    return (cascade or default_cascade()).cycle


def cascade_overrides(
    overrides: Mapping[str, Any], values: Mapping[str, Any] | None = None
) -> tuple[dict[str, Any], Callable[[ModelParams], CascadeSettings | None]]:
    """Split an offline tool's ``--set`` items into the model's and the cascade servo's
    (servo.*): the model overrides, and a function of the loaded parameters that gives the
    cascade settings in drive.model = servo (None in kinematic mode, where servo.* given is a
    ParameterError: they would do nothing), the ``--set`` items on the node parameter values
    ``values`` (default the shipped ones)."""
    servo = {k: v for k, v in overrides.items() if k.startswith("servo.")}
    model = {k: v for k, v in overrides.items() if not k.startswith("servo.")}

    def settings(params: ModelParams) -> CascadeSettings | None:
        if params.drive.model != "servo":
            if servo:
                raise ParameterError(
                    f"{next(iter(servo))}: a cascade servo setting needs --set drive.model=servo"
                )
            return None
        try:
            return default_cascade(servo, values)
        except ValueError as exc:
            raise ParameterError(str(exc)) from None

    return model, settings


def node_profile(values: Mapping[str, Any]) -> ProfileLimits:
    """The limits of planned motion (servo.*) of node parameter values, capped at the axis'
    envelope (limits.*) as the node caps them (axis/settings.Settings.limits)."""
    planned = ProfileLimits(
        values["servo.max_velocity"], values["servo.max_acceleration"], values["servo.max_jerk"]
    )
    return planned.within(values["limits.max_speed"], values["limits.max_acceleration"])


@functools.cache
def default_profile() -> ProfileLimits:
    """The node's default limits of planned motion (servo.*), for offline runs too."""
    return node_profile(node_defaults())


@dataclass(frozen=True)
class NodeValues:
    """The node parameters an offline run takes: every node parameter's value by name, the
    model overrides (group.key → value) and the file they came from. By default
    (:func:`offline_defaults`) the shipped values and no model override: an offline run keeps
    config/ballscrew.yaml as it is (the paper's model); ``--node-params FILE``
    (:func:`read_node_file`) gives the node's, model.* included."""

    values: Mapping[str, Any]
    model: Mapping[str, Any]
    source: str

    def load(self, params_file: str | None, overrides: Mapping[str, Any]) -> ModelParams:
        """The run's model parameters: ``params_file`` (else the node's model_params_file, else
        config/ballscrew.yaml), the node's model.* on it, ``overrides`` (--set) on top."""
        path = params_file or self.values["model_params_file"] or None
        return load_params(path, {**self.model, **overrides} or None)


def offline_defaults() -> NodeValues:
    """What an offline run takes without ``--node-params``: the shipped values, no model.*."""
    return NodeValues(node_defaults(), {}, str(NODE_CONFIG))


def read_node_file(path: str | Path) -> NodeValues:
    """The node's parameters when it starts with the params file ``path`` on top of the shipped
    one (``ballscrew-axis --ros-args --params-file path``, in the namespace the file's section
    names): the file's values checked as the node checks them (a parameter it does not have, a
    type other than rcl reads, out of range: ParameterError naming the file and the parameter),
    its model.* on the shipped ones, checked against the model tree."""
    try:
        tree = read_yaml_file(path)
    except YamlInputError as exc:
        raise ParameterError(str(exc)) from None
    given: dict[str, Any] = {}
    for section in _node_sections(tree, str(path)):
        given.update(_dotted(section, ""))
    _refuse_unknown(given, path)
    values = node_defaults()
    values.update({k: _file_value(k, v, path) for k, v in given.items() if k in NODE_PARAMETERS})
    model = _model_overrides({**_shipped_values(), **given}, path)
    return NodeValues(values, model, str(path))


def _node_sections(tree: Any, source: str) -> list[Mapping[str, Any]]:
    """The ``ros__parameters`` sections of a params file the node takes, as rclpy takes them
    (rclpy Node.get_parameters): every section whose name, with ``/*`` read as one name and
    ``/**`` as any number, matches the node's full name, in the file's order, a later one
    overriding an earlier (``feed_axis`` is ``/feed_axis``). The full name is ``/feed_axis``, or
    ``/NS/feed_axis`` when the file has a section of that name: an offline run is one axis, so a
    file with sections for two is refused, saying so."""
    if not isinstance(tree, Mapping):
        raise ParameterError(f"{source}: expected a mapping of node names ('/**:', 'feed_axis:')")
    names = {key: key if str(key).startswith("/") else f"/{key}" for key in tree}
    axes = sorted({n for n in names.values() if "*" not in n and n.rsplit("/", 1)[-1] == NODE_NAME})
    if len(axes) > 1:
        raise ParameterError(
            f"{source}: sections for {' and '.join(axes)}: an offline run is one axis; "
            "give a file with one of them (or '/**:')"
        )
    fqn = axes[0] if axes else f"/{NODE_NAME}"
    keys = [k for k in tree if re.fullmatch(names[k].replace("/*", r"(/\w+)"), fqn)]
    if not keys:
        raise ParameterError(
            f"{source}: no section for the node: expected '{ALL_NODES}:' or '{NODE_NAME}:' "
            f"(or '/NAMESPACE/{NODE_NAME}:'), found {', '.join(map(str, tree)) or 'none'}"
        )
    sections = []
    for key in keys:
        section = tree[key]
        if not isinstance(section, Mapping) or not isinstance(section.get(PARAMETERS_KEY), Mapping):
            raise ParameterError(f"{source}: {key}: expected a '{PARAMETERS_KEY}:' mapping")
        sections.append(section[PARAMETERS_KEY])
    return sections
