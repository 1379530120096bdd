# SPDX-License-Identifier: Apache-2.0
"""A three-axis machine: X, Y and Z feed axes in /x_axis, /y_axis, /z_axis, each a feed_axis
node with config/feed_axis.yaml and its own config/machine/<axis>_axis.yaml, and a
robot_state_publisher with frame_prefix "<axis>_axis/" so the three axes share one /tf.
(`ballscrew-machine` starts the same nodes without ROS launch.)

    ros2 launch ballscrew_ros machine.launch.py
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch_ros.actions import Node

from launch import LaunchDescription

AXES = ("x", "y", "z")


def generate_launch_description() -> LaunchDescription:
    share = Path(get_package_share_directory("ballscrew_ros"))
    urdf = (share / "urdf" / "ballscrew_axis.urdf").read_text()
    nodes = []
    for axis in AXES:
        ns = f"{axis}_axis"
        nodes += [
            Node(package="ballscrew_ros", executable="feed_axis", name="feed_axis",
                 namespace=ns, output="screen", emulate_tty=True,
                 parameters=[str(share / "config" / "feed_axis.yaml"),
                             str(share / "config" / "machine" / f"{ns}.yaml")]),
            Node(package="robot_state_publisher", executable="robot_state_publisher",
                 name="robot_state_publisher", namespace=ns, output="screen",
                 parameters=[{"robot_description": urdf, "frame_prefix": f"{ns}/"}]),
        ]
    return LaunchDescription(nodes)
