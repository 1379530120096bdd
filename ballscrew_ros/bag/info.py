# SPDX-License-Identifier: Apache-2.0
"""The text `ros2 bag info` prints, for a bag read by reader.bag_info."""

from __future__ import annotations

from datetime import datetime, timezone

from .reader import BagInfo


def format_info(info: BagInfo) -> str:
    """`ros2 bag info` layout: files, size, storage, duration, start/end, messages, topics."""
    meta = info.metadata
    end_ns = meta.start_ns + meta.duration_ns
    lines = [
        "",
        f"Files:             {meta.file_name}",
        f"Bag size:          {_size(info.size_bytes)}",
        "Storage id:        mcap",
        f"ROS Distro:        {meta.ros_distro}",
        f"Duration:          {_seconds(meta.duration_ns)}s",
        f"Start:             {_stamp(meta.start_ns)}",
        f"End:               {_stamp(end_ns)}",
        f"Messages:          {meta.message_count}",
    ]
    topics = [
        f"Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | "
        f"Serialization Format: {t.serialization_format}"
        for t in meta.topics
    ]
    lines.append("Topic information: " + ("\n                   ".join(topics) if topics else ""))
    lines.append("Service:           0")
    lines.append("Service information: ")
    lines.append(f"Chunks:            {info.chunk_count} ({', '.join(info.compression) or 'none'})")
    for key, value in meta.custom_data.items():
        first = value.splitlines()[0] if value else ""
        more = " ..." if "\n" in value else ""
        lines.append(f"Custom data:       {key}: {first[:80]}{more}")
    return "\n".join(lines) + "\n"


def _seconds(ns: int) -> str:
    return f"{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"


def _stamp(ns: int) -> str:
    when = datetime.fromtimestamp(ns // 1_000_000_000, tz=timezone.utc)
    return f"{when:%b %e %Y %H:%M:%S}.{ns % 1_000_000_000:09d} ({_seconds(ns)})"


def _size(n: int) -> str:
    size = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.1f} {unit}" if unit != "B" else f"{n} B"
        size /= 1024
    return f"{n} B"
