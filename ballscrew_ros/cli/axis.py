# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-axis` / `ros2 run ballscrew_ros feed_axis`: the feed-axis node.

Loads the shipped config/feed_axis.yaml first; `--ros-args --params-file FILE` and `-p name:=value`
given by the user override it. SIGINT/SIGTERM stop the simulation thread, which finalizes a
recording while ROS still runs (a second signal during that is ignored, with a word), then ROS
shuts down. Exit codes: 0 after a signal, 2 for bad arguments or parameters, 3 when the
simulation thread died (reported as ERROR in /diagnostics first; ros/node.py's watchdog), so a
launch file's ``respawn`` restarts the axis.
"""

from __future__ import annotations

import argparse
import sys
import threading

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.node_settings import NODE_CONFIG
from ballscrew_ros.params import ParameterError
from ballscrew_ros.ros.parameters import check_overrides
from ballscrew_ros.ros.rclpy_private import RCLError
from ballscrew_ros.ros.signals import Stopping, spin_until_shutdown


def _executor(name: str) -> Executor:
    """The executor for subscriptions, services and parameters. ``single`` by default: with the
    Kilted wheels here, rclpy.experimental.EventsExecutor (a third of the cost per message) did
    not deliver messages published by other processes, so it is opt-in (``--executor events``)."""
    if name == "events":
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor()
    return SingleThreadedExecutor()


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(
        prog="ballscrew-axis",
        description=__doc__.splitlines()[0],
        allow_abbrev=False,
        epilog="ROS arguments follow --ros-args (-p name:=value, "
        "--params-file FILE, -r __ns:=/x_axis).",
    )
    ap.add_argument(
        "--executor",
        choices=("single", "events"),
        default="single",
        help="rclpy executor for callbacks (default single)",
    )
    opts, ros_args = ap.parse_known_args(argv)
    try:
        ros_args = check_overrides(ros_args)
    except ParameterError as exc:
        print(f"feed_axis: {exc}", file=sys.stderr)
        return 2
    args = ["feed_axis", "--ros-args", "--params-file", str(NODE_CONFIG), "--", *ros_args]
    from ballscrew_ros.ros.node import EXIT_SIMULATION_FAILED, FeedAxisNode

    stopping = Stopping("feed_axis")
    try:
        context = rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:  # an unparsable --params-file, a malformed argument
        print(f"feed_axis: bad ROS arguments: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    with context:
        try:
            node = FeedAxisNode()
        except (
            BallscrewError,
            InvalidParameterValueException,
            InvalidParameterTypeException,
        ) as exc:
            print(f"feed_axis: {exc}", file=sys.stderr)
            return 2
        node.context.on_shutdown(stopping.event.set)
        node.on_fatal(stopping.event.set)  # the simulation thread died: exit, for respawn
        executor = _executor(opts.executor)
        executor.add_node(node)
        spinner = threading.Thread(
            target=spin_until_shutdown, args=(executor,), name="executor", daemon=True
        )
        try:
            spinner.start()
            if node.prepare(stopping.event):
                node.start()
                node.get_logger().info(
                    f"feed axis running: backend {node.driver.session.backend.name}, output "
                    f"period {node.driver.session.output_period * 1e3:g} ms, speed_factor "
                    f"{node.driver.settings.speed_factor:g}"
                )
            stopping.event.wait()
        finally:
            node.stop()  # finalizes the recording and says so while ROS still runs
            executor.shutdown(timeout_sec=1.0)
            spinner.join(timeout=5.0)
            node.destroy_node()
    Stopping.ignore_late_signals()
    return EXIT_SIMULATION_FAILED if node.failure else 0


if __name__ == "__main__":
    sys.exit(main())
