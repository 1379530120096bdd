# SPDX-License-Identifier: Apache-2.0
"""The feed axis with its TF: the feed_axis node and robot_state_publisher with the URDF.

    ros2 launch ballscrew_ros feed_axis.launch.py [namespace:=x_axis] [params_file:=FILE]
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    share = Path(get_package_share_directory("ballscrew_ros"))
    urdf = (share / "urdf" / "ballscrew_axis.urdf").read_text()
    namespace = LaunchConfiguration("namespace")
    params_file = LaunchConfiguration("params_file")
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the axis, e.g. x_axis"),
        DeclareLaunchArgument("params_file",
                              default_value=str(share / "config" / "feed_axis.yaml"),
                              description="feed_axis parameters (/**: ros__parameters:)"),
        Node(package="ballscrew_ros", executable="feed_axis", name="feed_axis",
             namespace=namespace, parameters=[params_file], output="screen",
             emulate_tty=True),
        OpaqueFunction(function=_state_publisher, args=[urdf]),
    ])


def _state_publisher(context, urdf: str) -> list[Node]:
    """robot_state_publisher for the axis; under a namespace the node's frames and joint name
    default to '<ns>/...' (ros/parameters.py), so prefix the URDF's joint and the TF frames."""
    ns = LaunchConfiguration("namespace").perform(context).strip("/")
    prefix = f"{ns}/" if ns else ""
    urdf = urdf.replace('name="feed_axis_joint"', f'name="{prefix}feed_axis_joint"')
    return [Node(package="robot_state_publisher", executable="robot_state_publisher",
                 name="robot_state_publisher", namespace=ns,
                 parameters=[{"robot_description": urdf, "frame_prefix": prefix}],
                 output="screen")]
