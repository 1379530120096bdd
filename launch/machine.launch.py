# SPDX-License-Identifier: Apache-2.0
"""A three-axis machine: X, Y and Z feed axes in /x_axis, /y_axis, /z_axis, each a feed_axis
node with config/feed_axis.yaml and its own config/machine/<axis>_axis.yaml, and the machine's
TF: one tree with the root frame ``machine`` (REP 103: x, y horizontal, z up), each axis fixed
to it in its direction of travel (ballscrew_ros/description.py). One robot_state_publisher per
axis reads that axis' joint_states; each has the whole machine description, so every one of
them publishes the same fixed transforms and /robot_description is the machine wherever it is
read. (`ballscrew-machine` starts the same feed_axis nodes without ROS launch.)

    ros2 launch ballscrew_ros machine.launch.py
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch_ros.actions import Node

from ballscrew_ros.description import MACHINE_MOUNTS, machine_description
from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    share = Path(get_package_share_directory("ballscrew_ros"))
    machine = machine_description((share / "urdf" / "ballscrew_axis.urdf").read_text())
    nodes = []
    for axis in MACHINE_MOUNTS:
        ns = f"{axis}_axis"
        nodes += [
            Node(
                package="ballscrew_ros",
                executable="feed_axis",
                name="feed_axis",
                namespace=ns,
                output="screen",
                emulate_tty=True,
                parameters=[
                    str(share / "config" / "feed_axis.yaml"),
                    str(share / "config" / "machine" / f"{ns}.yaml"),
                ],
            ),
            Node(
                package="robot_state_publisher",
                executable="robot_state_publisher",
                name="robot_state_publisher",
                namespace=ns,
                output="screen",
                parameters=[{"robot_description": machine}],
            ),
        ]
    return LaunchDescription(nodes)
