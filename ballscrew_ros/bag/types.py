# SPDX-License-Identifier: Apache-2.0
"""Message definitions and type hashes for bag schemas, without importing rclpy.

A schema in a ROS 2 MCAP file is the `ros2msg` text of a type followed by every nested
definition (separated by `=` lines and `MSG: pkg/Type` headers), and each channel carries the
type's RIHS01 hash. Both come from the rosbags type store for the ROS 2 distribution the wheels
are built for (Kilted). A type the store does not know (a driver's own message) is read from its
installed `.msg` file (`share/<pkg>/msg/<Type>.msg` under AMENT_PREFIX_PATH or this Python's
prefix) with all nested types it needs, and hashed the same way.
"""

from __future__ import annotations

import os
import struct
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import TypesysError
from rosbags.typesys.store import Typestore

from .errors import BagError

ROS_DISTRO = "kilted"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"


@dataclass(frozen=True)
class MessageType:
    """A message type as a bag stores it."""

    name: str  # "sensor_msgs/msg/Imu"
    definition: str  # ros2msg text with every nested definition
    type_hash: str  # "RIHS01_<64 hex>"


@cache
def typestore() -> Typestore:
    """The rosbags type store of the ROS distribution the package targets (plus loaded types)."""
    store = getattr(Stores, f"ROS2_{ROS_DISTRO.upper()}", Stores.LATEST)
    return get_typestore(store)


def normalize_type_name(name: str) -> str:
    """'pkg/msg/Type' for 'pkg/msg/Type' or 'pkg/Type'; BagError for anything else."""
    parts = name.strip().split("/")
    if len(parts) == 2 and all(parts):
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != "msg":
        raise BagError(f"message type {name!r} is not of the form 'pkg/msg/Type'")
    return "/".join(parts)


@cache
def message_type(name: str) -> MessageType:
    """Definition and RIHS01 hash of a message type such as 'sensor_msgs/msg/Imu'."""
    name = normalize_type_name(name)
    store = typestore()
    if name not in store.fielddefs:
        register_installed_type(store, name)
    try:
        definition, _ = store.generate_msgdef(name, ros_version=2)
        type_hash = store.hash_rihs01(name)
    except (TypesysError, KeyError) as exc:
        raise BagError(f"message type {name!r}: cannot build its definition ({exc})") from None
    return MessageType(name=name, definition=definition, type_hash=type_hash)


def register_installed_type(store: Typestore, name: str) -> None:
    """Register `name` and the nested types `store` lacks from their installed .msg files."""
    pending = [name]
    while pending:
        current = pending.pop()
        if current in store.fielddefs:
            continue
        text = _installed_msg_text(current)
        try:
            types = get_types_from_msg(text, current)
        except TypesysError as exc:
            raise BagError(
                f"message type {current!r}: cannot parse its .msg file ({exc})"
            ) from None
        store.register(types)
        for _, fields in types.values():
            pending.extend(t for t in _nested_type_names(fields) if t not in store.fielddefs)


def _installed_msg_text(name: str) -> str:
    """The .msg file of `name` under an install prefix (AMENT_PREFIX_PATH, then this Python's)."""
    package, _, type_name = name.split("/")
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in [*prefixes, sys.prefix]:
        path = Path(prefix) / "share" / package / "msg" / f"{type_name}.msg"
        if path.is_file():
            try:
                return path.read_text(encoding="utf-8")
            except OSError as exc:
                raise BagError(
                    f"message type {name!r}: cannot read {path}: {exc.strerror}"
                ) from None
    raise BagError(
        f"message type {name!r} is unknown: not in the type store and no "
        f"share/{package}/msg/{type_name}.msg is installed"
    )


def _nested_type_names(fields: list[Any]) -> list[str]:
    names = []
    for _, desc in fields:
        while desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            desc = desc[1][0]
        if desc[0] == Nodetype.NAME:
            names.append(desc[1])
    return names


def canonical_cdr(data: bytes, msgtype: str) -> bytes:
    """The same message re-encoded by rosbags' serializer, which zeroes the CDR alignment
    padding (rclpy's leaves it uninitialised, so equal messages can differ byte for byte across
    processes): equal values, equal bytes."""
    name = normalize_type_name(msgtype)
    return bytes(typestore().serialize_cdr(decode_cdr(data, name), name))


def decode_cdr(data: bytes, msgtype: str) -> Any:
    """A CDR message as rosbags' message dataclass, read as rclpy reads it: bytes after the end
    of the message are ignored. rclpy's serializer hands back its buffer at the size it reserved,
    longer than the message (8 bytes after a JointState's empty float64 sequence, 28 after a
    two-point JointTrajectory), which rosbags' ``deserialize_cdr`` refuses ("CDR message size
    mismatch"); the node records the commands it received that way. BagError if the bytes do
    not hold such a message."""
    name = normalize_type_name(msgtype)
    if len(data) < 4 or data[:2] not in (b"\x00\x00", b"\x00\x01"):
        raise BagError(f"{name}: not a CDR message (encapsulation header {data[:4].hex()!r})")
    store = typestore()
    msgdef = store.get_msgdef(name)
    decode = msgdef.deserialize_cdr_le if data[1] else msgdef.deserialize_cdr_be
    try:
        message, _ = decode(memoryview(data)[4:], 0, msgdef.cls, store)
    except UnicodeDecodeError as exc:  # (a ValueError)
        raise BagError(
            f"{name}: the message cannot be decoded: a string is not UTF-8 "
            f"(byte 0x{exc.object[exc.start]:02x})"
        ) from None
    except (struct.error, ValueError):  # unpack_from, numpy's frombuffer past the end
        raise BagError(
            f"{name}: the message cannot be decoded: it ends early ({len(data)} bytes)"
        ) from None
    except (SerdeError, IndexError) as exc:
        raise BagError(f"{name}: the message cannot be decoded: {exc}") from None
    return message
