# SPDX-License-Identifier: Apache-2.0
"""The axis without ROS: the driver that applies commands and run-time settings to a Session at
output-period boundaries (driver.py, for the node and replay alike), the command checks on the
messages' fields (commands.py), the node's structure and settings (settings.py), a sample row's
output values (outputs.py), the drive's cascade servo (cascade.py) and the fine interpolator of
position streams (setpoints.py). Pure Python; imports no rclpy and no message package."""
