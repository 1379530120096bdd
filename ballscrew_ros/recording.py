# SPDX-License-Identifier: Apache-2.0
"""What a feed_axis recording holds besides the messages: the custom_data keys that describe the
run, the topic roles, their types and offered QoS, and the texts of the applied parameters and
of the label. The contract between the node's recorder (ros/recorder.py, which writes it) and
replay (which reads it); no ROS import, so an offline replay needs no ROS install."""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from typing import Any

from ballscrew_ros import __version__
from ballscrew_ros.axis.settings import Settings, runtime_settings, settings_values
from ballscrew_ros.bag.qos import DEFAULT_QOS, TopicQos
from ballscrew_ros.node_settings import RUNTIME
from ballscrew_ros.params import SPALL_SURFACES

#: custom_data keys
KEY_PARAMETERS = "ballscrew_ros.parameters"  # JSON: every node parameter by name
KEY_MODEL = "ballscrew_ros.model_params"  # JSON: the resolved model parameter tree
KEY_BACKEND = "ballscrew_ros.backend"
KEY_VERSION = "ballscrew_ros.version"
KEY_COMMAND_LINE = "ballscrew_ros.command_line"  # JSON list
KEY_NODE = "ballscrew_ros.node"
KEY_TOPICS = "ballscrew_ros.topics"  # JSON: role → topic name
KEY_START = "ballscrew_ros.start_time_ns"  # model time of the first recorded boundary
KEY_ORIGIN = "stamp_origin_ns"  # ROS time [ns] of model time 0
#: JSON: the imperfections in effect (their names) and the model's imperfections group, the
#: recording's label (issue 26 item 7)
KEY_IMPERFECTIONS = "ballscrew_ros.imperfections"
#: the role of ``<node>/imperfections`` (std_msgs/String): the same label, as a latched topic
LABEL = "imperfections"
#: the QoS the node offers the label with, and under which a bag records it: REP 2003's latched
#: pattern (reliable, transient_local, keep_last 1, as robot_description has it), so a late
#: subscriber gets it, and ``ros2 bag play`` (or ballscrew-play) of the bag latches it again
LATCHED_QOS = TopicQos(depth=1, durability="transient_local")


@dataclass(frozen=True)
class RecordTopics:
    """Topic names (resolved) and types by role."""

    names: dict[str, str]
    types: dict[str, str]


def record_topics(names: dict[str, str], node_name: str) -> RecordTopics:
    """Roles → names and ROS type names; ``names`` has the node's resolved topic names."""
    types = {
        "cmd_vel": "geometry_msgs/msg/TwistStamped",
        "cmd_force": "geometry_msgs/msg/WrenchStamped",
        "pose": "geometry_msgs/msg/PoseStamped",
        "accel": "geometry_msgs/msg/AccelStamped",
        "imu": "sensor_msgs/msg/Imu",
        "deflection": "geometry_msgs/msg/Vector3Stamped",
        "joint_states": "sensor_msgs/msg/JointState",
        "contact": "std_msgs/msg/Float64MultiArray",
        "diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
        "clock": "rosgraph_msgs/msg/Clock",
        "parameters": "std_msgs/msg/String",
        "reset": "std_msgs/msg/Empty",
        "cmd_position": "geometry_msgs/msg/PointStamped",
        "joint_commands": "sensor_msgs/msg/JointState",
        "joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
        "following_error": "std_msgs/msg/Float64",
        "servo_state": "std_msgs/msg/Float64MultiArray",
        LABEL: "std_msgs/msg/String",
    }
    names = {
        **names,
        "parameters": f"{node_name}/applied_parameters",
        "reset": f"{node_name}/reset",
    }
    return RecordTopics(
        names={r: names[r] for r in types if r in names},
        types={r: t for r, t in types.items() if r in names},
    )


def role_qos(role: str) -> tuple[TopicQos, ...]:
    """The offered QoS a bag records for the topic of ``role``."""
    return (LATCHED_QOS,) if role == LABEL else (DEFAULT_QOS,)


def settings_json(settings: Settings) -> str:
    """The run-time parameters, as JSON (name → value): the applied_parameters text."""
    return json.dumps(settings_values(settings), sort_keys=True)


def settings_from_message(msg: Any) -> Settings:
    """The Settings of an applied_parameters message (std_msgs/String: rclpy's or rosbags'),
    inverse of :func:`settings_json`; ValueError if its text is not such a set."""
    values = json.loads(msg.data)
    if not isinstance(values, dict) or set(values) != set(RUNTIME):
        raise ValueError(f"applied_parameters: expected the run-time parameters {RUNTIME}")
    return runtime_settings(values)


def custom_data(
    parameters: dict[str, Any],
    model_tree: dict[str, Any],
    backend: str,
    node_name: str,
    topics: RecordTopics,
) -> dict[str, str]:
    """The run's description stored with the bag."""
    return {
        KEY_PARAMETERS: json.dumps(parameters, sort_keys=True),
        KEY_MODEL: json.dumps(model_tree, sort_keys=True),
        KEY_BACKEND: backend,
        KEY_VERSION: __version__,
        KEY_COMMAND_LINE: json.dumps(sys.argv),
        KEY_NODE: node_name,
        KEY_TOPICS: json.dumps(topics.names, sort_keys=True),
        KEY_IMPERFECTIONS: label_json(model_tree),
    }


def label_json(model_tree: dict[str, Any]) -> str:
    """The label's text: :func:`imperfection_label` as JSON (custom_data and the topic)."""
    return json.dumps(imperfection_label(model_tree), sort_keys=True)


def imperfection_label(model_tree: dict[str, Any]) -> dict[str, Any]:
    """``{"in_effect": [...], "parameters": {...}}`` of a model parameter tree: which
    imperfections the run has (``ball_diameter_scatter``, ``preload_loss``, ``lead_error``,
    ``screw_waviness``, ``nut_waviness``, ``nut_spall``, ``screw_spall``, ``ball_spall``; empty
    for the perfect screw) and the imperfections group that sets them."""
    group = model_tree["imperfections"]
    deviation = group["ball_diameter_deviation"]
    scatter = (deviation is not None and any(d != 0.0 for d in deviation)) or group[
        "ball_diameter_sigma"
    ] > 0.0
    schedule = group["preload_schedule_fraction"]
    loss = group["preload_loss_per_km"] > 0.0 or (
        schedule is not None and any(f != 1.0 for f in schedule)
    )

    def nonzero(key: str) -> bool:
        values = group.get(key)  # (a tree of an older version may lack the key)
        return values is not None and any(v != 0.0 for v in values)

    def spalled(code: int) -> bool:
        """Whether a spall of the surface ``code`` has a depth."""
        surface, depth = group.get("spall_surface"), group.get("spall_depth")
        return (
            surface is not None
            and depth is not None
            and any(c == code and d > 0.0 for c, d in zip(surface, depth))
        )

    in_effect = [
        name
        for name, on in (
            ("ball_diameter_scatter", scatter),
            ("preload_loss", loss),
            ("lead_error", nonzero("lead_error")),
            ("screw_waviness", nonzero("screw_waviness_amplitude")),
            ("nut_waviness", nonzero("nut_waviness_amplitude")),
            *((f"{surface}_spall", spalled(code)) for code, surface in enumerate(SPALL_SURFACES)),
        )
        if on
    ]
    return {"in_effect": in_effect, "parameters": group}
