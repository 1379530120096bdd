# SPDX-License-Identifier: Apache-2.0
"""Recorder: raw rclpy subscriptions written to a BagWriter (the core of `ballscrew-record`).

Each topic is subscribed with `raw=True`, so the callback gets the CDR bytes as published and
the writer stores them unchanged. The type comes from `--type` or from the ROS graph; the QoS
follows the publishers (reliable unless one is best-effort, transient-local only if all are),
and their offered profiles are what the bag records, as `ros2 bag record` does. log_time is the
node clock at reception (so `use_sim_time` lines it up with /clock), publish_time the
publisher's source timestamp. A topic is subscribed once it has a publisher (also with `--type`,
so the QoS can follow it); topics without one are looked for again every 0.5 s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.qos import DEFAULT_QOS, qos_from_rclpy
from ballscrew_ros.bag.rosmsg import message_class, type_hash_text
from ballscrew_ros.bag.types import message_type, normalize_type_name
from ballscrew_ros.bag.writer import BagWriter

SUBSCRIPTION_DEPTH = 1000  # deep enough that a slow disk does not drop messages
DISCOVERY_PERIOD = 0.5  # s


def parse_type_overrides(entries: Sequence[str]) -> dict[str, str]:
    """{topic: 'pkg/msg/Type'} from 'topic:=pkg/msg/Type' entries; BagError if malformed."""
    types = {}
    for entry in entries:
        topic, sep, type_name = entry.partition(":=")
        if not sep or not topic.strip() or not type_name.strip():
            raise BagError(f"--type {entry!r} is not of the form TOPIC:=pkg/msg/Type")
        types[topic.strip()] = normalize_type_name(type_name)
    return types


def graph_type(node: Node, topic: str, wanted: str | None) -> str | None:
    """The type the topic's publishers use (None while it has none); BagError on a conflict."""
    types = sorted({info.topic_type for info in node.get_publishers_info_by_topic(topic)})
    if not types:
        return None
    if wanted is not None:
        if wanted not in types:
            raise BagError(
                f"topic {topic!r} has type {', '.join(types)} on the ROS graph, "
                f"not {wanted} as given by --type"
            )
        return wanted
    if len(types) > 1:
        raise BagError(
            f"topic {topic!r} has several types ({', '.join(types)}); choose one with --type"
        )
    return types[0]


class Recorder:
    """Subscribes to `topics` on `node` and writes every message to `writer`."""

    def __init__(
        self, node: Node, writer: BagWriter, topics: Sequence[str], types: Mapping[str, str]
    ) -> None:
        self.node = node
        self.writer = writer
        self.types = dict(types)
        self.error: BagError | None = None  # a write failure: the caller stops recording
        self._waiting = list(dict.fromkeys(topics))
        self._subscriptions: list[Any] = []
        self._clock = node.get_clock()
        self.subscribe_discovered()
        self._timer = node.create_timer(DISCOVERY_PERIOD, self.subscribe_discovered)

    @property
    def waiting(self) -> list[str]:
        """Topics not subscribed yet."""
        return list(self._waiting)

    def subscribe_discovered(self) -> None:
        """Subscribe to each waiting topic that is now on the graph (errors are logged)."""
        for topic in list(self._waiting):
            try:
                type_name = graph_type(self.node, topic, self.types.get(topic))
                if type_name is None:
                    continue
                self._subscribe(topic, type_name)
            except BagError as exc:
                self.node.get_logger().error(f"not recording {topic}: {exc}")
            self._waiting.remove(topic)

    def _subscribe(self, topic: str, type_name: str) -> None:
        publishers = [
            info
            for info in self.node.get_publishers_info_by_topic(topic)
            if info.topic_type == type_name
        ]
        definition = message_type(type_name)
        for info in publishers:
            offered = type_hash_text(info.topic_type_hash)
            if offered.startswith("RIHS01_") and offered != definition.type_hash:
                raise BagError(
                    f"topic {topic!r}: the publisher's type hash {offered} differs "
                    f"from the installed {type_name} ({definition.type_hash})"
                )
        offered_qos = [qos_from_rclpy(info.qos_profile) for info in publishers] or [DEFAULT_QOS]
        self.writer.add_topic(topic, type_name, qos=offered_qos, definition=definition)
        self._subscriptions.append(
            self.node.create_subscription(
                message_class(type_name),
                topic,
                self._callback(topic),
                _subscription_qos(publishers),
                raw=True,
            )
        )
        self.node.get_logger().info(f"recording {topic} [{type_name}]")

    def _callback(self, topic: str) -> Any:
        def on_message(data: bytes, info: Any) -> None:
            if self.error is not None:
                return
            try:
                self.writer.write(
                    topic, data, self._clock.now().nanoseconds, int(info["source_timestamp"])
                )
            except BagError as exc:
                self.error = exc
                self.node.get_logger().error(str(exc))

        return on_message


def _subscription_qos(publishers: Sequence[Any]) -> QoSProfile:
    profiles = [p.qos_profile for p in publishers]
    reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in profiles)
    latched = bool(profiles) and all(
        q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in profiles
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=SUBSCRIPTION_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
