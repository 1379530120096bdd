# SPDX-License-Identifier: Apache-2.0
"""Split a command line into the tool's own arguments and the ROS arguments after --ros-args.

rclpy's `remove_ros_args` also strips legacy `from:=to` remaps, which would eat
`ballscrew-record --type TOPIC:=pkg/msg/Type`; so only an explicit --ros-args section goes
to rclpy.
"""

from __future__ import annotations

import sys

ROS_ARGS = "--ros-args"


def split_ros_args(argv: list[str] | None) -> tuple[list[str], list[str]]:
    """(own arguments, arguments for rclpy.init) of `argv` (default: sys.argv[1:])."""
    args = list(sys.argv[1:] if argv is None else argv)
    if ROS_ARGS not in args:
        return args, []
    start = args.index(ROS_ARGS)
    end = args.index("--", start) if "--" in args[start:] else len(args)
    return args[:start] + args[end + 1 :], args[start:end]
