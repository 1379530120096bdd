<?xml version="1.0"?>
<!-- The ball-screw feed axis (MODEL.md frame: z along the screw, origin at the fixed-bearing end).
     feed_axis_joint is the worktable's position along the screw (joint_states from the feed_axis
     node: position m, velocity m/s, effort = axial contact force N). The accelerometer sits on the
     nut's end face; its frame matches the node's imu_frame_id. feed_axis_motor_joint is the
     servo motor's rotor (drive.model = servo only: joint_states then carries it, rad, rad/s,
     effort = motor torque N·m; the kinematic axis has no motor, and its screw link stays fixed). Dimensions: config/ballscrew.yaml
     (screw 1 m, shaft diameter 40 mm, nut sections +-44 mm about the nut centre). -->
<robot name="ballscrew_axis">
  <link name="feed_axis_base"/>

  <link name="screw">
    <visual>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="1.0"/></geometry>
    </visual>
  </link>
  <joint name="screw_mount" type="fixed">
    <parent link="feed_axis_base"/>
    <child link="screw"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- the motor at the fixed-bearing end, in line with the screw; its rotor turns the screw -->
  <link name="motor_rotor">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1.5e-3"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <geometry><box size="0.03 0.005 0.1"/></geometry>
    </visual>
  </link>
  <joint name="feed_axis_motor_joint" type="continuous">
    <parent link="feed_axis_base"/>
    <child link="motor_rotor"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" velocity="196"/>
  </joint>

  <link name="worktable">
    <inertial>
      <mass value="58.0"/>
      <inertia ixx="1.0" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="1.0"/>
    </inertial>
    <visual>
      <origin xyz="0.09 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.3 0.2"/></geometry>
    </visual>
  </link>
  <!-- position = nut centre from the fixed end, nominal travel plus the dynamic displacement -->
  <joint name="feed_axis_joint" type="prismatic">
    <parent link="feed_axis_base"/>
    <child link="worktable"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.054" upper="0.946" effort="20000" velocity="0.5"/>
  </joint>

  <link name="accelerometer"/>
  <!-- on the nut's end face: the nut sections end 44 mm from the nut centre -->
  <joint name="accelerometer_mount" type="fixed">
    <parent link="worktable"/>
    <child link="accelerometer"/>
    <origin xyz="0 0.03 0.044" rpy="0 0 0"/>
  </joint>
</robot>
