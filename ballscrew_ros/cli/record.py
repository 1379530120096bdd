# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-record -o BAG TOPIC [TOPIC ...]`: record ROS topics into a rosbag2/MCAP bag.

Types come from the ROS graph (or `--type TOPIC:=pkg/msg/Type`); SIGINT or SIGTERM finalizes
the bag (summary, metadata.yaml). ROS arguments (`--ros-args ...`) go to rclpy.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import threading
import time

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ballscrew_ros import __version__
from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.types import message_type
from ballscrew_ros.bag.writer import BagWriter, refuse_existing
from ballscrew_ros.cli.ros_args import split_ros_args
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.ros.signals import Stopping
from ballscrew_ros.ros.topic_recorder import Recorder, graph_type, parse_type_overrides


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-record", description=__doc__.splitlines()[0])
    ap.add_argument("topics", nargs="+", metavar="TOPIC", help="topics to record")
    ap.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="BAG",
        help="bag directory to create (never overwritten)",
    )
    ap.add_argument(
        "--type",
        action="append",
        default=[],
        metavar="TOPIC:=pkg/msg/Type",
        help="type of a topic instead of the one on the graph (repeatable)",
    )
    ap.add_argument(
        "--wait",
        type=float,
        default=2.0,
        metavar="S",
        help="wait up to S seconds for the topics' publishers before starting [s]",
    )
    ap.add_argument(
        "--flush-period",
        type=float,
        default=1.0,
        metavar="S",
        help="write and fsync the open chunk this often; a kill loses at most about this much [s]",
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    own, ros_args = split_ros_args(argv)
    args = parser().parse_args(own)
    try:
        types = parse_type_overrides(args.type)
        for type_name in types.values():
            message_type(type_name)  # an unknown type fails before anything starts
        refuse_existing(args.output)  # at once, not after the discovery wait
        command = sys.argv if argv is None else ["ballscrew-record", *argv]
        writer = BagWriter(
            args.output,
            flush_period=args.flush_period,
            custom_data={"package_version": __version__, "command_line": shlex.join(command)},
        )
    except BagError as exc:
        print(f"ballscrew-record: {exc}", file=sys.stderr)
        return 2  # bad input, like every other CLI of the package
    stopping = Stopping("ballscrew-record")  # a signal never lands inside a bag write
    rclpy.init(args=["ballscrew-record", *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    node = Node("ballscrew_record")
    rc = 0
    opened = False
    try:
        _wait_for_publishers(node, args.topics, types, args.wait, stopping.event)
        writer.open()
        opened = True
        recorder = Recorder(node, writer, args.topics, types)
        for topic in recorder.waiting:
            node.get_logger().info(f"waiting for a publisher on {topic}")
        while recorder.error is None and not stopping.event.is_set():
            rclpy.spin_once(node, timeout_sec=0.1)
        rc = 1 if recorder.error is not None else 0
    except BagError as exc:  # a topic of another type than --type says, or no bag possible
        print(f"ballscrew-record: {exc}", file=sys.stderr)
        rc = 2
    finally:
        if opened:
            rc = _close(writer, rc)
        node.destroy_node()
        rclpy.try_shutdown()
        Stopping.ignore_late_signals()
    return rc


def _wait_for_publishers(
    node: Node, topics: list[str], types: dict[str, str], timeout: float, stop: threading.Event
) -> None:
    """Give discovery up to `timeout` s (less after a signal); a type conflict is a BagError
    before the bag exists."""
    end = time.monotonic() + timeout
    missing = list(topics)
    while missing and time.monotonic() < end and not stop.is_set():
        rclpy.spin_once(node, timeout_sec=0.05)
        missing = [t for t in missing if graph_type(node, t, types.get(t)) is None]


def _close(writer: BagWriter, rc: int) -> int:
    try:
        writer.close()
    except BagError as exc:
        print(f"ballscrew-record: {exc}", file=sys.stderr)
        return 1
    if writer.failure is None:
        print(
            f"ballscrew-record: wrote {writer.message_count} messages to {writer.path}",
            file=sys.stderr,
        )
    return rc


if __name__ == "__main__":
    sys.exit(main())
