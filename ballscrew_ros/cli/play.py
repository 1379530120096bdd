# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-play BAG [--rate R] [--clock [HZ]] [--loop]`: publish a bag's topics on ROS with
the recorded timing (for pip-only installs without `ros2 bag play`)."""

from __future__ import annotations

import argparse
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.cli.ros_args import split_ros_args
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.ros.bag_player import PlayOptions, play


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-play", description=__doc__.splitlines()[0])
    ap.add_argument("bag", help="bag directory")
    ap.add_argument("--rate", type=float, default=1.0, help="speed factor (2: twice as fast)")
    ap.add_argument(
        "--clock",
        type=float,
        nargs="?",
        const=40.0,
        default=0.0,
        metavar="HZ",
        help="publish /clock with the bag time at HZ (default 40 Hz)",
    )
    ap.add_argument("--loop", action="store_true", help="play again and again")
    ap.add_argument(
        "--wait-for-subscribers",
        type=float,
        default=0.0,
        metavar="S",
        help="wait up to S seconds until every topic has a subscriber [s]",
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    own, ros_args = split_ros_args(argv)
    args = parser().parse_args(own)
    options = PlayOptions(
        rate=args.rate,
        clock_hz=args.clock,
        loop=args.loop,
        wait_for_subscribers=args.wait_for_subscribers,
    )
    rclpy.init(args=["ballscrew-play", *ros_args])
    node = Node("ballscrew_play")
    try:
        count = play(node, args.bag, options)
        print(f"ballscrew-play: published {count} messages from {args.bag}", file=sys.stderr)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except BagError as exc:
        print(f"ballscrew-play: {exc}", file=sys.stderr)
        return 2
    except Exception:
        if rclpy.ok():
            raise
        return 0  # a signal shut rclpy down mid-publish (rclpy raises RCLError then)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
