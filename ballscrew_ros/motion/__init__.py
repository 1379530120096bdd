# SPDX-License-Identifier: Apache-2.0
"""Motion commands of the virtual axis in model time, pure Python and no ROS: the jerk-limited
position profile (ruckig), trajectory interpolation, the G-code subset and the part-program
runner. The session applies them; the node and the CLIs only build them."""
