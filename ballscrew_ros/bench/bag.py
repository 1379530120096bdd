# SPDX-License-Identifier: Apache-2.0
"""Encoding throughput of BagWriter against rosbags' writer and bare mcap (prints msg/s).

    ballscrew-bench bag [--messages N]
    ballscrew-bench bag --memory-minutes M [--speed S]

(or ``python -m ballscrew_ros.bench.bag``).

The payloads are sensor_msgs/Imu messages serialized once by rclpy (what the node writes at
its output rate); each writer gets the same bytes, so only the encoding is timed, including
chunking, zstd compression and closing the file.

`--memory-minutes` instead records M minutes of what the node writes (7 topics at 1 kHz,
100 to 400 bytes a message) S times faster than real time, the flush period divided by S so
that chunks per recorded second stay what the node makes (1 MiB chunks filling, plus one flush
a second), each writer in a fresh process, and prints the slope of its resident memory (least
squares after the first fifth) in MB per recorded minute, against bare mcap Writer flushed the
same way, which keeps mcap's chunk index objects (issue 16 D13).
"""

from __future__ import annotations

import argparse
import multiprocessing
import random
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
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


def rates(
    fns: Mapping[str, Callable[[Path, list[bytes]], None]], data: list[bytes], repeats: int
) -> dict[str, float]:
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


NODE_RATE = 1000  # Hz, messages per topic
NODE_SIZES = (100, 150, 200, 250, 300, 350, 400)  # bytes, one topic each
SAMPLE_S = 10.0  # recorded seconds between resident memory samples


def rss_mb() -> float:
    """Resident memory of this process (VmRSS), MB."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def record_like_the_node(
    kind: str,
    seconds: float,
    speed: float,
    out: multiprocessing.Queue[tuple[list[tuple[float, float]], float]],
) -> None:
    """Child process: write `seconds` of node-like traffic, paced at `speed` times real time;
    put (recorded s, RSS MB) samples and the chunk count on `out`."""
    rnd = random.Random(1)
    payloads = [rnd.randbytes(n) for n in NODE_SIZES]
    topics = [f"/t{i}" for i in range(len(payloads))]
    samples: list[tuple[float, float]] = []
    steps, start = int(seconds * NODE_RATE), time.monotonic()
    with tempfile.TemporaryDirectory() as tmp:
        if kind == "bagwriter":
            bag = BagWriter(Path(tmp) / "bag", flush_period=1.0 / speed).open()
            for topic in topics:
                bag.add_topic(topic, "std_msgs/msg/String")

            def write(i: int, t: int, data: bytes) -> None:
                bag.write(topics[i], data, t)

            flush_each_second, finish = None, bag.close
        else:
            f = open(Path(tmp) / "bare.mcap", "wb")  # noqa: SIM115 (closed by finish)
            mcap = Writer(f, chunk_size=1024 * 1024, compression=CompressionType.ZSTD)
            mcap.start(profile="ros2")
            schema = mcap.register_schema("std_msgs/msg/String", "ros2msg", b"")
            channels = [mcap.register_channel(t, "cdr", schema) for t in topics]

            def write(i: int, t: int, data: bytes) -> None:
                mcap.add_message(channels[i], t, data, t)

            def finish() -> None:
                mcap.finish()
                f.close()

            def flush() -> None:  # once a recorded second (BagWriter flushes on its own)
                mcap.flush()

            flush_each_second = flush
        for step in range(steps):
            if step % 10 == 0:  # pace in batches of 10 ms of recording
                lag = start + step / NODE_RATE / speed - time.monotonic()
                if lag > 0:
                    time.sleep(lag)
            t = step * 1_000_000
            for i, data in enumerate(payloads):
                write(i, t, step.to_bytes(8, "little") + data[8:])
            if step % NODE_RATE == 0:
                if flush_each_second is not None:
                    flush_each_second()
                if step % int(SAMPLE_S * NODE_RATE) == 0:
                    samples.append((step / NODE_RATE, rss_mb()))
        samples.append((steps / NODE_RATE, rss_mb()))
        finish()
    out.put((samples, time.monotonic() - start))


def slope_mb_min(samples: list[tuple[float, float]], after: float) -> float:
    """Least-squares slope of (recorded s, RSS MB) from the fraction `after` on, MB/min."""
    t = np.array([s for s, _ in samples])
    m = np.array([r for _, r in samples])
    fit = t >= after * t[-1]
    return float(np.polyfit(t[fit] / 60.0, m[fit], 1)[0])


def memory_slopes(minutes: float, speed: float) -> dict[str, tuple[float, float, float, float]]:
    """Writer → (RSS slope MB per recorded minute after the first fifth, the same over the
    second half, RSS at the end MB, wall seconds)."""
    ctx = multiprocessing.get_context("spawn")
    result = {}
    for kind in ("bagwriter", "bare"):
        queue = ctx.Queue()
        child = ctx.Process(target=record_like_the_node, args=(kind, 60.0 * minutes, speed, queue))
        child.start()
        samples, wall = queue.get()
        child.join()
        result[kind] = (
            slope_mb_min(samples, 0.2),
            slope_mb_min(samples, 0.5),
            samples[-1][1],
            wall,
        )
    return result


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    ap = argparse.ArgumentParser(prog="ballscrew-bench bag", description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument(
        "--memory-minutes",
        type=float,
        metavar="M",
        help="record M minutes like the node and print the RSS slope instead",
    )
    ap.add_argument(
        "--speed",
        type=float,
        default=10.0,
        metavar="S",
        help="with --memory-minutes: times faster than real time (default 10)",
    )
    args = ap.parse_args(argv)
    if args.memory_minutes is not None:
        if not (args.memory_minutes > 0 and args.speed > 0):
            ap.error("--memory-minutes and --speed must be > 0")
        print(
            f"{args.memory_minutes:g} recorded minutes, 7 topics at {NODE_RATE} Hz, "
            f"{args.speed:g}x real time; RSS slope after the first fifth "
            "(and over the second half), MB per recorded minute:"
        )
        names = {
            "bagwriter": "BagWriter (flusher thread)",
            "bare": "bare mcap Writer, flush() each second",
        }
        figures = memory_slopes(args.memory_minutes, args.speed)
        for kind, (slope, late, end, wall) in figures.items():
            print(
                f"  {names[kind]:40s} {slope:7.3f} ({late:6.3f}) MB/min, "
                f"RSS at end {end:6.1f} MB, {wall:5.0f} s wall"
            )
        return 0
    data = payloads(args.messages)
    print(f"{args.messages} Imu messages of {len(data[0])} bytes, best of {args.repeats}:")
    fns = {
        "BagWriter (mcap Writer, flusher, checks)": bench_bagwriter,
        "rosbags rosbag2 Writer v9 mcap": bench_rosbags,
        "bare mcap Writer": bench_bare_mcap,
    }
    for name, value in rates(fns, data, args.repeats).items():
        print(f"  {name:42s} {value:10.0f} msg/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
