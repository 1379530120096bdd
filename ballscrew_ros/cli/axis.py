"""`ballscrew-axis` / `ros2 run ballscrew_ros feed_axis`: the feed-axis node.

Loads the shipped config/feed_axis.yaml first; `--ros-args --params-file FILE` and `-p name:=value`
given by the user override it. SIGINT/SIGTERM stop the simulation thread and finalize a recording.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.params import ParameterError
from ballscrew_ros.solvers.errors import ConvergenceError

DEFAULT_PARAMS = Path(__file__).resolve().parent.parent / "config" / "feed_axis.yaml"


def _executor(name: str):
    """The executor for subscriptions, services and parameters. ``single`` by default: with the
    Kilted wheels here, rclpy.experimental.EventsExecutor (a third of the cost per message) did
    not deliver messages published by other processes, so it is opt-in (``--executor events``)."""
    if name == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(prog="ballscrew-axis", description=__doc__.splitlines()[0],
                                 allow_abbrev=False,
                                 epilog="ROS arguments follow --ros-args (-p name:=value, "
                                        "--params-file FILE, -r __ns:=/x_axis).")
    ap.add_argument("--executor", choices=("single", "events"), default="single",
                    help="rclpy executor for callbacks (default single)")
    opts, ros_args = ap.parse_known_args(argv)
    defaults = ["--ros-args", "--params-file", str(DEFAULT_PARAMS), "--"]
    args = ["feed_axis", *(defaults if DEFAULT_PARAMS.is_file() else []), *ros_args]
    from ballscrew_ros.ros.node import FeedAxisNode
    node = None
    try:
        with rclpy.init(args=args):
            try:
                node = FeedAxisNode()
            except (ValueError, ParameterError, ConvergenceError,
                    InvalidParameterValueException, InvalidParameterTypeException) as exc:
                print(f"feed_axis: {exc}", file=sys.stderr)
                return 2
            executor = _executor(opts.executor)
            executor.add_node(node)
            node.start()
            node.get_logger().info(
                f"feed axis running: backend {node.driver.session.backend.name}, output period "
                f"{node.driver.session.output_period * 1e3:g} ms, speed_factor "
                f"{node.driver.settings.speed_factor:g}")
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.stop()
            node.close_recording()
    return 0


if __name__ == "__main__":
    sys.exit(main())
