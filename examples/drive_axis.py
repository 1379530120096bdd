# SPDX-License-Identifier: Apache-2.0
"""Moves the feed axis 10 mm and reads joint_states until it is there (run it next to a running
``ballscrew-axis``, on the same ROS_DOMAIN_ID)."""

import rclpy
from geometry_msgs.msg import Point, PointStamped
from sensor_msgs.msg import JointState

rclpy.init()
node = rclpy.create_node("drive_axis")
states: list[JointState] = []
node.create_subscription(JointState, "joint_states", states.append, 10)
move = node.create_publisher(PointStamped, "cmd_position", 10)
target = None
while rclpy.ok():
    rclpy.spin_once(node, timeout_sec=1.0)
    if not states:
        continue  # no joint_states yet: the node is starting
    position = states[-1].position[0]  # the nut's travel from the fixed bearing [m]
    target = position + 0.010 if target is None else target
    if abs(position - target) < 1e-6:
        break
    move.publish(PointStamped(point=Point(z=target)))  # sent again until the axis is there
print(f"axis at {position * 1e3:.3f} mm (target {target * 1e3:.3f} mm)")
