# SPDX-License-Identifier: Apache-2.0
"""The node's outputs as the experiments watch them: subscribe to every output topic (each
message reduced to its count of non-finite fields), read /diagnostics, find the node's inputs."""

from __future__ import annotations

from ballscrew_ros.stress.rig import Probe, non_finite, wait_for

OUTPUTS = {
    "worktable/imu": "sensor_msgs/msg/Imu",
    "worktable/accel": "geometry_msgs/msg/AccelStamped",
    "worktable/deflection": "geometry_msgs/msg/Vector3Stamped",
    "worktable/pose": "geometry_msgs/msg/PoseStamped",
    "joint_states": "sensor_msgs/msg/JointState",
    "worktable/contact": "std_msgs/msg/Float64MultiArray",
}
IMU = "worktable/imu"
DIAG = "/diagnostics"


def watch_outputs(probe: Probe, ns: str = "") -> None:
    """Subscribe to every output of the axis in namespace ``ns`` and to /diagnostics."""
    from ballscrew_ros.stress.commands import message_class

    for topic, type_name in OUTPUTS.items():
        keep = (
            (lambda m: (non_finite(m), m.position[0] if m.position else None))
            if topic == "joint_states"
            else non_finite
        )
        probe.subscribe(message_class(type_name), topic_in(ns, topic), keep=keep, depth=2000)
    watch_diagnostics(probe)


def watch_diagnostics(probe: Probe) -> None:
    """Subscribe to /diagnostics, keeping every message."""
    from diagnostic_msgs.msg import DiagnosticArray

    probe.subscribe(DiagnosticArray, DIAG, keep=True, depth=100)


def topic_in(ns: str, topic: str) -> str:
    return topic if topic.startswith("/") or not ns else f"{ns}/{topic}"


def non_finite_outputs(probe: Probe, ns: str = "") -> dict[str, int]:
    """Messages with a NaN or infinite field, per output topic."""
    counts = {}
    for topic in OUTPUTS:
        kept = [k for _, k in probe.got(topic_in(ns, topic))]
        counts[topic] = sum(1 for k in kept if (k[0] if isinstance(k, tuple) else k))
    return counts


def joint_positions(probe: Probe, ns: str = "") -> list[float]:
    return [k[1] for _, k in probe.got(topic_in(ns, "joint_states")) if k[1] is not None]


def diagnostics(
    probe: Probe, since: float = 0.0, name_part: str = ""
) -> list[tuple[int, str, dict[str, str]]]:
    """(level, message, values) of the axis's /diagnostics since ``since``, in order."""
    out = []
    for _, m in probe.got(DIAG, since):
        for status in m.status:
            if name_part in status.name:
                out.append(
                    (
                        status.level[0] if isinstance(status.level, bytes) else int(status.level),
                        status.message,
                        {kv.key: kv.value for kv in status.values},
                    )
                )
    return out


def last_diag(probe: Probe, name_part: str = "") -> dict[str, str]:
    d = diagnostics(probe, 0.0, name_part)
    return d[-1][2] if d else {}


def node_inputs(probe: Probe, node: str = "feed_axis", ns: str = "/") -> dict[str, str]:
    """The node's subscriptions: relative topic name → type (the first)."""
    prefix = "" if ns == "/" else ns
    wait_for(
        lambda: (node, ns) in probe.node.get_node_names_and_namespaces(),
        f"node {ns}/{node} in the ROS graph",
        30.0,
    )
    found: dict[str, str] = {}
    for topic, types in probe.node.get_subscriber_names_and_types_by_node(node, ns):
        rel = (
            topic[len(prefix) + 1 :]
            if prefix and topic.startswith(prefix + "/")
            else topic.lstrip("/")
        )
        found[rel] = types[0]
    return found


def node_rate_hz(probe: Probe, since: float, until: float, output_hz: float = 1000.0) -> float:
    """The node's own output rate over the /diagnostics windows published in [since, until):
    its model RTF (model time per wall time) × the output rate; one imu per output period."""
    rtf = [
        float(v.get("rtf", "nan"))
        for t, m in probe.got(DIAG, since)
        if t < until
        for v in [{kv.key: kv.value for kv in m.status[0].values}]
    ]
    return output_hz * sum(rtf) / len(rtf) if rtf else float("nan")
