# SPDX-License-Identifier: Apache-2.0
"""Encoding throughput of BagWriter against rosbags' writer and bare mcap (prints msg/s).

    python -m ballscrew_ros.ros.bag_bench [--messages N]

The payloads are sensor_msgs/Imu messages serialized once by rclpy (what the node writes at
its output rate); each writer gets the same bytes, so only the encoding is timed, including
chunking, zstd compression and closing the file.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from mcap.writer import CompressionType, Writer
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter
from sensor_msgs.msg import Imu

from ballscrew_ros.bag.types import typestore
from ballscrew_ros.bag.writer import BagWriter
from ballscrew_ros.entry import prepare_process

TOPIC = "/axis/imu"
TYPE = "sensor_msgs/msg/Imu"


def payloads(n: int) -> list[bytes]:
    """n serialized Imu messages with distinct values (compression sees real variety)."""
    out = []
    for i in range(n):
        msg = Imu()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i, 1000)
        msg.header.frame_id = "worktable"
        msg.linear_acceleration.z = 9.81 + 1e-3 * i
        msg.angular_velocity.x = 1e-6 * i
        out.append(serialize_message(msg))
    return out


def bench_bagwriter(path: Path, data: list[bytes]) -> None:
    with BagWriter(path) as bag:
        bag.add_topic(TOPIC, TYPE)
        for i, raw in enumerate(data):
            bag.write(TOPIC, raw, i * 1_000_000)


def bench_rosbags(path: Path, data: list[bytes]) -> None:
    with RosbagsWriter(path, version=9, storage_plugin=StoragePlugin.MCAP) as bag:
        conn = bag.add_connection(TOPIC, TYPE, typestore=typestore())
        for i, raw in enumerate(data):
            bag.write(conn, i * 1_000_000, raw)


def bench_bare_mcap(path: Path, data: list[bytes]) -> None:
    path.mkdir()
    with open(path / "bare.mcap", "wb") as f:
        writer = Writer(f, chunk_size=1024 * 1024, compression=CompressionType.ZSTD)
        writer.start(profile="ros2")
        schema = writer.register_schema(TYPE, "ros2msg", b"")
        channel = writer.register_channel(TOPIC, "cdr", schema)
        for i, raw in enumerate(data):
            writer.add_message(channel, i * 1_000_000, raw, i * 1_000_000)
        writer.finish()


def rates(fns: dict[str, Callable[[Path, list[bytes]], None]], data: list[bytes],
          repeats: int) -> dict[str, float]:
    """Best of `repeats` runs per writer in messages per second; the writers take turns, so a
    busy moment of the (shared) machine does not favour one of them."""
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(repeats):
        for name, fn in fns.items():
            with tempfile.TemporaryDirectory() as tmp:
                start = time.perf_counter()
                fn(Path(tmp) / "bag", data)
                best[name] = min(best[name], time.perf_counter() - start)
    return {name: len(data) / seconds for name, seconds in best.items()}


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    data = payloads(args.messages)
    print(f"{args.messages} Imu messages of {len(data[0])} bytes, best of {args.repeats}:")
    fns = {"BagWriter (mcap Writer, flusher, checks)": bench_bagwriter,
           "rosbags rosbag2 Writer v9 mcap": bench_rosbags,
           "bare mcap Writer": bench_bare_mcap}
    for name, value in rates(fns, data, args.repeats).items():
        print(f"  {name:42s} {value:10.0f} msg/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
