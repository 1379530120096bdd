# SPDX-License-Identifier: Apache-2.0
"""metadata.yaml of a rosbag2 bag directory (version 9, the fields `ros2 bag record` writes)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ballscrew_ros.file_input import MAX_YAML_BYTES, read_regular
from ballscrew_ros.yaml_io import YamlInputError, load_yaml, short_text

from .errors import BagDiskFullError, BagError, BagNeedsRepairError, is_disk_full
from .qos import offered_qos_yaml, parse_offered_qos
from .types import MESSAGE_ENCODING, ROS_DISTRO

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
STORAGE_ID = "mcap"


@dataclass
class TopicRecord:
    """One topic of a bag with its message count."""

    name: str
    type: str
    type_hash: str
    offered_qos: str  # the offered_qos_profiles YAML string
    message_count: int = 0
    serialization_format: str = MESSAGE_ENCODING


@dataclass
class BagMetadata:
    """What metadata.yaml says about a one-file bag; times are log times in ns."""

    file_name: str
    topics: list[TopicRecord]
    message_count: int = 0
    start_ns: int = 0
    end_ns: int = 0  # log time of the last message
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ROS_DISTRO

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns) if self.message_count else 0


def metadata_yaml(meta: BagMetadata) -> str:
    """The metadata.yaml text."""
    return _dump({"rosbag2_bagfile_information": _bagfile_information(meta)})


def serialized_metadata(meta: BagMetadata) -> str:
    """The text rosbag2 stores in the MCAP metadata record `rosbag2` (no top-level key)."""
    return _dump(_bagfile_information(meta)).strip()


def _dump(data: dict[str, Any]) -> str:
    return str(yaml.safe_dump(data, sort_keys=False, default_flow_style=False))


def _bagfile_information(meta: BagMetadata) -> dict[str, Any]:
    start = meta.start_ns if meta.message_count else 0
    info = {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_ID,
        "duration": {"nanoseconds": meta.duration_ns},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": meta.message_count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": t.serialization_format,
                    # version 9 stores the profiles as a YAML list, the channels as a string
                    "offered_qos_profiles": load_yaml(t.offered_qos, t.name) or [],
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.message_count,
            }
            for t in meta.topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [meta.file_name],
        "files": [
            {
                "path": meta.file_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": meta.duration_ns},
                "message_count": meta.message_count,
            }
        ],
        "custom_data": dict(meta.custom_data) or None,
        "ros_distro": meta.ros_distro,
    }
    return info


def write_metadata(bag_dir: Path, meta: BagMetadata) -> None:
    """Write metadata.yaml atomically (temp file, fsync, rename)."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_name(METADATA_FILE + ".tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as out:
            out.write(metadata_yaml(meta))
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        kind = BagDiskFullError if is_disk_full(exc) else BagError
        raise kind(f"cannot write {path}: {exc.strerror or exc}") from None


def read_metadata(bag_dir: Path) -> BagMetadata:
    """Parse metadata.yaml; BagError naming what is missing or malformed."""
    path = Path(bag_dir) / METADATA_FILE
    if not os.path.lexists(path):
        raise BagNeedsRepairError(f"{path} is missing (run `ballscrew-bag repair {bag_dir}`)")
    text = read_regular(path, MAX_YAML_BYTES, "metadata.yaml", BagError)
    try:
        info = load_yaml(text, str(path))["rosbag2_bagfile_information"]
        files = info["relative_file_paths"]
        topics = [
            TopicRecord(
                name=t["topic_metadata"]["name"],
                type=t["topic_metadata"]["type"],
                type_hash=t["topic_metadata"].get("type_description_hash", ""),
                offered_qos=_qos_text(t["topic_metadata"].get("offered_qos_profiles", "")),
                message_count=int(t["message_count"]),
                serialization_format=t["topic_metadata"]["serialization_format"],
            )
            for t in info["topics_with_message_count"]
        ]
        count = int(info["message_count"])
        start = int(info["starting_time"]["nanoseconds_since_epoch"])
        duration = int(info["duration"]["nanoseconds"])
        return BagMetadata(
            file_name=files[0] if files else "",
            topics=topics,
            message_count=count,
            start_ns=start,
            end_ns=start + duration,
            custom_data={str(k): str(v) for k, v in (info.get("custom_data") or {}).items()},
            ros_distro=str(info.get("ros_distro", "")),
        )
    except YamlInputError as exc:
        raise BagNeedsRepairError(f"{exc} (run `ballscrew-bag repair {bag_dir}`)") from None
    # OverflowError: a count or time written as .inf or 1e400 (YAML reads a float), which int()
    # cannot take
    except (TypeError, KeyError, ValueError, IndexError, AttributeError, OverflowError) as exc:
        why = f"{type(exc).__name__}: {short_text(exc)}"
        raise BagNeedsRepairError(
            f"{path} is malformed ({why}); run `ballscrew-bag repair {bag_dir}`"
        ) from None


def _qos_text(value: object) -> str:
    """Version 9 stores a list, version 8 a YAML string; normalise to the string."""
    if isinstance(value, str):
        return value
    return offered_qos_yaml(parse_offered_qos(yaml.safe_dump(value))) if value else ""
