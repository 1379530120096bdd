# SPDX-License-Identifier: Apache-2.0
"""ballscrew_ros: a nonlinear ball-screw feed-drive model as a virtual CNC feed axis for ROS 2.

Importing it changes nothing in the importer's process: the entry points set up their own
(BLAS threads, plot backend) with :func:`ballscrew_ros.entry.prepare_process`.
"""

__version__ = "0.1.0"
