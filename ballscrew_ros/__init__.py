"""ballscrew_ros: a nonlinear ball-screw feed-drive model as a virtual CNC feed axis for ROS 2."""

__version__ = "0.1.0"
