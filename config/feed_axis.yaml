# Parameters of the feed_axis node, and the only place their defaults are written: the node
# declares them with these values, and the offline runs (Session, ballscrew-sim,
# ballscrew-program) take their servo limits (limits.*, servo.*) from here too; with
# `--node-params FILE` they take your params file on top of this one, as the node does.
# ballscrew_ros/node_settings.py describes every name (type, range, unit, description);
# `ros2 param describe /feed_axis <name>` prints it; test/test_schema.py checks that this file
# and those descriptions agree (every parameter here, of its type, in range; nothing else).
# Loaded by default by `ballscrew-axis` / `ros2 run ballscrew_ros feed_axis`; a
# `--ros-args --params-file FILE` or `-p name:=value` overrides any key.
/**:
  ros__parameters:
    publish_rate: 1000          # imu + accel and the model's output period (1 ms) [Hz]
    pose_rate: 100              # pose, joint_states, contact [Hz]; must divide publish_rate
    publish_clock: false        # publish /clock (model time); commanders then use_sim_time
    cmd_vel_stamped: true       # cmd_vel is geometry_msgs/TwistStamped (false: Twist)
    start_position: 0.5         # ξ = z_nut / L at the start
    fixed_position: false       # hold ξ constant (the paper's assumption)
    backend: auto               # auto (compiled fast path where it exists) | fast | reference
    # Not set here: frame_id (default feed_axis_base; pose, accel, commands), imu_frame_id
    # (default accelerometer), joint_name (default feed_axis_joint) and motor_joint_name
    # (default feed_axis_motor_joint, in servo mode) take the node's namespace
    # (-r __ns:=/x_axis → x_axis/feed_axis_base), which a value in a params file would not:
    # set them in your own file only to override that (config/machine/x_axis.yaml does).
    diagnostics_period: 1.0     # [s, wall clock]
    speed_factor: 1.0           # 1 = real time, > 1 faster, 0 = as fast as possible
    thread_priority: 0          # SCHED_FIFO priority of the simulation thread (1-99); 0 = normal
    limits:
      max_speed: 0.5            # [m/s] (30 m/min)
      max_acceleration: 5.0     # [m/s^2]
      max_force: 20000.0        # largest accepted force component of cmd_force / excitation [N]
    servo:                      # planned motion: cmd_position, joint_trajectory, programs
      max_velocity: 0.25        # [m/s] (15 m/min, the rapid); capped at limits.max_speed
      max_acceleration: 2.5     # [m/s^2]; capped at limits.max_acceleration
      max_jerk: 100.0           # [m/s^3]
      # the cascade servo of drive.model = servo (docs/guides/servo-drive.md: how they were tuned)
      kv: 30.0                  # position loop gain K_v [1/s] (1.8 (m/min)/mm)
      velocity_gain: 2.0        # velocity loop K_p [N·m·s/rad]: crossover K_p/J_total ≈ 80 Hz
      velocity_integral_time: 0.008  # T_i [s]; 0 = P only
      current_loop_bandwidth: 1000.0 # torque loop, first-order lag [Hz]
      velocity_feedforward: 0.0 # 0-1; 1 removes the v/K_v following error
      acceleration_feedforward: 0.0  # 0-1; torque feedforward J_total·a/p
      feedback: motor_encoder   # motor_encoder (semi-closed) | linear_scale (full-closed)
      cycle: 2.5e-4             # drive sample time [s]: a multiple of model.integrator.dt
      stream_stop_after: 3.0    # joint_commands stream: late intervals bridged, then a smooth stop
    command_timeout: 0.5        # [s model time] without a fresh cmd_vel the axis ramps to 0; 0 = off
    command_max_age: 1.0        # [s] commands stamped further from now are rejected; 0 = off
    max_lag: 0.1                # [s wall] lag after which pacing stops catching up
    excitation:
      amplitude: [0.0, 0.0, 0.0]  # harmonic force A on the worktable x, y, z [N]
      frequency: 0.0            # f [Hz], ω = 2πf
    imu:
      gravity: [0.0, 0.0, 0.0]  # piezoelectric accelerometer: no gravity; e.g. [0, 0, 9.80665]
    record:
      path: ""                  # bag directory to record to (must not exist); empty = off
      flush_period: 1.0         # [s] at most this much is lost on a kill
    axis:
      gravity_axial: 0.0        # [m/s^2] along the screw: 0 = horizontal, -9.80665 = vertical, z up
    foxglove:
      port: 0                   # Foxglove WebSocket live view (e.g. 8765); 0 = off
      address: 127.0.0.1        # the live view binds here: this machine only (0.0.0.0: network)
    model_params_file: ""       # model parameter YAML (partial tree); empty = config/ballscrew.yaml
    model:
      drive:
        # The node runs the servo drive: a motor, coupling and twisting screw push the nut, and
        # the cascade servo (servo.* above) follows the commands, as on a CNC axis.
        # config/ballscrew.yaml stays kinematic (the paper's imposed motion, its figures);
        # `-p model.drive.model:=kinematic` runs the node that way.
        model: servo
      integrator:
        # Newmark step: 5e-5 s instead of the paper's 1e-6 s (config/ballscrew.yaml), with the
        # Newton factor kept 20 steps (modified Newton, residual checked every step). The live
        # axis must keep up with the wall clock: 20 steps per 1 ms output period, 5 per 250 µs
        # drive cycle; the average-acceleration scheme is stable at any step. Against 1e-5 s
        # with the exact tangent, on a 6 m/min move (test/axis/test_node_step.py): following
        # error within 0.1 µm, motor torque within 3 % of its RMS, the table's acceleration
        # power below 450 Hz within 2 %. Use 1e-6 s offline (ballscrew-sim) when the paper's
        # accuracy matters.
        dt: 5.0e-5
        tangent_refresh: 20
