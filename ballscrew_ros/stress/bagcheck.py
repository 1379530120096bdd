# SPDX-License-Identifier: Apache-2.0
"""Reading a recorded bag back with a reader independent of the project's (the mcap package,
CRCs checked): the log times of one topic."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any


def mcap_file(bag: Path) -> Path | None:
    files = sorted(bag.glob("*.mcap")) if bag.is_dir() else [bag]
    return files[0] if files and files[0].is_file() else None


def log_times(bag: Path, topic: str, header_stamps: type | None = None) -> list[int]:
    """Log times [ns] of ``topic``'s messages in the bag, in file order (raises on a bad file);
    with ``header_stamps`` (the message class) their header stamps instead."""
    from mcap.reader import make_reader

    path = mcap_file(bag)
    if path is None:
        raise FileNotFoundError(f"no .mcap file in {bag}")
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        messages = reader.iter_messages(topics=[topic], log_time_order=False)
        if header_stamps is None:
            return [m.log_time for _, _, m in messages]
        from rclpy.serialization import deserialize_message

        stamps: Iterator[Any] = (
            deserialize_message(m.data, header_stamps).header.stamp for _, _, m in messages
        )
        return [s.sec * 1_000_000_000 + s.nanosec for s in stamps]


def grid_share(times_ns: list[int], period_ns: int = 1_000_000) -> float:
    """Share of the times that lie on the output-period grid: whole periods after the first
    (stamps are the ROS time at the start plus model time, so the grid's origin is the start)."""
    if not times_ns:
        return 0.0
    return sum(1 for t in times_ns if (t - times_ns[0]) % period_ns == 0) / len(times_ns)
