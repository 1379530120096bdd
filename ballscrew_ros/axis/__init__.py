# SPDX-License-Identifier: Apache-2.0
"""The axis without ROS: the drive's cascade servo (cascade.py) and the fine interpolator of
position streams (setpoints.py). Pure Python; imports no rclpy."""
