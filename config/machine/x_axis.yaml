# The X axis of the three-axis machine (launch/machine.launch.py, ballscrew-machine): loaded
# on top of config/feed_axis.yaml in the namespace /x_axis. The TF frames carry the prefix
# robot_state_publisher adds there (frame_prefix "x_axis/"), so three axes share one /tf.
/**:
  ros__parameters:
    frame_id: x_axis/feed_axis_base
    imu_frame_id: x_axis/accelerometer
    start_position: 0.5
    axis:
      gravity_axial: 0.0        # horizontal axis: gravity is across the screw
    foxglove:
      port: 0                   # e.g. 8765 for a live view of this axis (ws://127.0.0.1:8765)
    model:
      integrator:
        # keep the Newton factor 100 steps (modified Newton, residual still checked every step):
        # about 30 % less CPU per step, equal to 1e-7 relative at dt = 1e-5 s (config/ballscrew.yaml)
        # — three axes share two cores here
        tangent_refresh: 100
