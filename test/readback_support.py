# SPDX-License-Identifier: Apache-2.0
"""The read-back of a node's recording (program_client.series_from_bag) in bulk against
reading every message through rclpy: equal series, and how many messages each deserialized."""

from __future__ import annotations

from pathlib import Path
from unittest import mock

import numpy as np
from rclpy.serialization import deserialize_message

from ballscrew_ros.motion.program import Series
from ballscrew_ros.ros import readback
from ballscrew_ros.ros.program_client import series_from_bag

ReadBack = tuple[Series, list[float], float]


def assert_same(a: ReadBack, b: ReadBack) -> None:
    """Equal series, bit for bit (NaN too), and equal command times."""
    for name in a[0].__dataclass_fields__:
        x, y = getattr(a[0], name), getattr(b[0], name)
        if x is None or y is None:
            assert x is None and y is None, name
            continue
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name
    assert a[1] == b[1] and (a[2] == b[2] or (np.isnan(a[2]) and np.isnan(b[2])))


def deserializations(bag: Path, bulk: bool) -> tuple[ReadBack, int]:
    """The read-back of ``bag``, and how many messages ros/readback.py deserialized through
    rclpy for it."""
    calls = 0

    def counting(data: bytes, cls: type) -> object:
        nonlocal calls
        calls += 1
        return deserialize_message(data, cls)

    with mock.patch.object(readback, "deserialize_message", counting):
        return series_from_bag(bag, bulk=bulk), calls


def read_both(bag: Path) -> tuple[int, int]:
    """rclpy's deserializations of the bulk read and of the per-message read of ``bag``, once
    their read-backs are checked equal."""
    bulk, in_bulk = deserializations(bag, True)
    per_message, calls = deserializations(bag, False)
    assert_same(bulk, per_message)
    return in_bulk, calls
