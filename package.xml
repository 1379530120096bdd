<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ballscrew_ros</name>
  <version>0.1.0</version>
  <description>A nonlinear dynamic model of a double-nut preloaded ball-screw feed drive (ball
    recirculation, Hertz contact, position-dependent shaft stiffness) as a real-time virtual CNC
    feed axis: ROS 2 node, MCAP recorder, replay, comparison with accelerometer logs, studies.</description>
  <maintainer email="maintainers@ballscrew-ros.invalid">ballscrew_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- setup.py (and test_package.py, which builds the package with it) -->
  <buildtool_depend>python3-setuptools</buildtool_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <!-- the launch file -->
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- the reports' HTML page (analysis/reports.py) -->
  <exec_depend>python3-markdown</exec_depend>
  <!-- the bag reader/writer: mcap (brought by mcap-ros2-support, with zstandard, which mcap
       requires; rosdistro has no zstandard key) and rosbags, both pip keys.
       test/test_rosdep_keys.py checks every key here against rosdistro's lists. -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <!-- dask, distributed, ruckig and foxglove-sdk have no rosdep key (rosdistro's
       "ruckig" and "foxglove-sdk" are the C++ library and the bridge): in a ROS install take
       them from pip with requirements-ros.txt. test/test_requirements.py keeps the lists in step. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-websockets</test_depend>
  <test_depend>python3-ruff-pip</test_depend>
  <test_depend>python3-mypy</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
