# SPDX-License-Identifier: Apache-2.0
"""The axis without ROS: the drive's cascade servo (cascade.py). Pure Python; imports no rclpy."""
