# SPDX-License-Identifier: Apache-2.0
"""QoS profiles as rosbag2 stores them: the `offered_qos_profiles` YAML of metadata version 9.

rosbag2 (metadata version 9) writes policies as lower-case names and durations as
`{sec, nsec}`; an infinite duration is RMW's `{9223372036, 854775807}`. The same string goes
into metadata.yaml and into each MCAP channel's `offered_qos_profiles` metadata.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import yaml

from ballscrew_ros.yaml_io import YamlInputError, load_yaml

from .errors import BagError

INFINITE_NS = 9_223_372_036_854_775_807  # RMW_DURATION_INFINITE


@dataclass(frozen=True)
class TopicQos:
    """One offered QoS profile (durations in ns; policies by their rosbag2 names)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False


DEFAULT_QOS = TopicQos()

_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")
# Integer codes of metadata version <= 8 (rmw enum values), for reading old bags.
_CODES = {
    "history": ["system_default", "keep_last", "keep_all", "unknown"],
    "reliability": ["system_default", "reliable", "best_effort", "unknown", "best_available"],
    "durability": ["system_default", "transient_local", "volatile", "unknown", "best_available"],
    "liveliness": [
        "system_default",
        "automatic",
        "manual_by_node",
        "manual_by_topic",
        "unknown",
        "best_available",
    ],
}


def offered_qos_yaml(profiles: list[TopicQos] | tuple[TopicQos, ...]) -> str:
    """The `offered_qos_profiles` string for these profiles."""
    items = []
    for qos in profiles:
        item: dict[str, Any] = {}
        for key, value in asdict(qos).items():
            if key.endswith("_ns"):
                item[key[:-3]] = {"sec": value // 1_000_000_000, "nsec": value % 1_000_000_000}
            else:
                item[key] = value
        items.append(item)
    if not items:
        return ""
    return str(yaml.safe_dump(items, sort_keys=False, default_flow_style=False)).strip()


def parse_offered_qos(text: str) -> list[TopicQos]:
    """Profiles from an `offered_qos_profiles` string (versions 8 and 9); BagError if malformed."""
    if not text or not text.strip():
        return []
    try:
        items = load_yaml(text, "offered_qos_profiles")
        return [_profile(item) for item in items]
    except YamlInputError as exc:
        raise BagError(str(exc)) from None
    except (TypeError, KeyError, ValueError, IndexError, AttributeError) as exc:
        raise BagError(f"offered_qos_profiles is malformed ({exc}): {text[:200]!r}") from None


def _profile(item: dict[str, Any]) -> TopicQos:
    fields: dict[str, Any] = {
        "depth": int(item["depth"]),
        "avoid_ros_namespace_conventions": bool(item.get("avoid_ros_namespace_conventions", False)),
    }
    for key, names in _CODES.items():
        value = item[key]
        fields[key] = names[value] if isinstance(value, int) else str(value).lower()
    for key in _DURATIONS:
        duration = item[key]
        fields[f"{key}_ns"] = int(duration["sec"]) * 1_000_000_000 + int(duration["nsec"])
    return TopicQos(**fields)


def qos_from_rclpy(profile: Any) -> TopicQos:
    """A TopicQos from an rclpy QoSProfile (duck-typed, so this module imports no rclpy)."""
    return TopicQos(
        history=profile.history.name.lower(),
        depth=int(profile.depth),
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline_ns=int(profile.deadline.nanoseconds),
        lifespan_ns=int(profile.lifespan.nanoseconds),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration_ns=int(profile.liveliness_lease_duration.nanoseconds),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )
