# SPDX-License-Identifier: Apache-2.0
"""The feed axis with its TF: the feed_axis node and robot_state_publisher with the URDF.

    ros2 launch ballscrew_ros feed_axis.launch.py [namespace:=x_axis] [params_file:=FILE]
        [joint_states_topic:=/topic_based_joint_states]

``joint_states_topic`` remaps the node's joint_states (and robot_state_publisher's input with
it): with ros2_control, joint_state_broadcaster publishes joint_states, so the twin's state goes
to a topic of its own that TopicBasedSystem reads (docs/tutorials/ros2-control.md shows the wiring).
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from ballscrew_ros.description import axis_description
from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    share = Path(get_package_share_directory("ballscrew_ros"))
    urdf = (share / "urdf" / "ballscrew_axis.urdf").read_text()
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "namespace", default_value="", description="namespace of the axis, e.g. x_axis"
            ),
            DeclareLaunchArgument(
                "params_file",
                default_value=str(share / "config" / "feed_axis.yaml"),
                description="feed_axis parameters (/**: ros__parameters:)",
            ),
            DeclareLaunchArgument(
                "joint_states_topic",
                default_value="joint_states",
                description="where the twin publishes its joint state, e.g. "
                "/topic_based_joint_states next to ros2_control's "
                "joint_state_broadcaster",
            ),
            OpaqueFunction(function=_nodes, args=[urdf]),
        ]
    )


def _nodes(context, urdf: str) -> list[Node]:
    """The axis and robot_state_publisher for it; under a namespace the node's frames and joint
    name default to '<ns>/...' (ros/parameters.py), and so are the URDF's links and joints."""
    ns = LaunchConfiguration("namespace").perform(context).strip("/")
    params_file = LaunchConfiguration("params_file").perform(context)
    remap = [("joint_states", LaunchConfiguration("joint_states_topic").perform(context))]
    return [
        Node(
            package="ballscrew_ros",
            executable="feed_axis",
            name="feed_axis",
            namespace=ns,
            parameters=[params_file],
            remappings=remap,
            output="screen",
            emulate_tty=True,
        ),
        Node(
            package="robot_state_publisher",
            executable="robot_state_publisher",
            name="robot_state_publisher",
            namespace=ns,
            remappings=remap,
            parameters=[{"robot_description": axis_description(urdf, ns)}],
            output="screen",
        ),
    ]
