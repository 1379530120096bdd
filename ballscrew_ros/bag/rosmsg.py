# SPDX-License-Identifier: Apache-2.0
"""rclpy message classes by type name, for the ROS-facing tools (record, play)."""

from __future__ import annotations

import importlib
from typing import Any

from .errors import BagError
from .types import normalize_type_name


def message_class(type_name: str) -> Any:
    """The Python class of 'pkg/msg/Type' (its package must be installed)."""
    package, _, name = normalize_type_name(type_name).split("/")
    try:
        module = importlib.import_module(f"{package}.msg")
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise BagError(
            f"message type {type_name!r} is not installed for rclpy (no {package}.msg.{name})"
        ) from None


def type_hash_text(type_hash: Any) -> str:
    """'RIHS01_<hex>' from rclpy's TypeHash (endpoint info), whatever its Python form."""
    text = str(type_hash)
    if text.startswith("RIHS01_"):
        return text
    value = getattr(type_hash, "value", None)
    version = getattr(type_hash, "version", 1)
    if value is not None:
        return f"RIHS{int(version):02d}_{bytes(value).hex()}"
    return text
