# SPDX-License-Identifier: Apache-2.0
"""The column sets of ballscrew-sim's and ballscrew-program's time series
(simulate.timeseries_columns), written out, so a test of either tool fails when a column
appears or goes."""

from __future__ import annotations

#: the time series of a kinematic run as it was before the drive had outputs (issue 20): the
#: drive's columns must not appear there, not even empty
KINEMATIC_COLUMNS = (
    "t,nut_position,feed_velocity,feed_acceleration,x_w,y_w,z_w,x_s,y_s,z_s,theta_x,theta_y,"
    "v_x_w,v_y_w,v_z_w,v_x_s,v_y_s,v_z_s,v_theta_x,v_theta_y,a_x_w,a_y_w,a_z_w,a_x_s,a_y_s,"
    "a_z_s,a_theta_x,a_theta_y,contact_force_x,external_force_x,contact_force_y,"
    "external_force_y,contact_force_z,external_force_z,loaded_balls_left,axial_load_left,"
    "contact_angle_left,loaded_balls_right,axial_load_right,contact_angle_right,"
    "newton_iterations"
).split(",")
#: the drive's columns of a servo-mode run (rad, rad/s, rad/s², N m, A, 0/1)
DRIVE_OUTPUTS = (
    "theta_m",
    "theta_n",
    "v_theta_m",
    "v_theta_n",
    "a_theta_m",
    "a_theta_n",
    "motor_angle",
    "motor_velocity",
    "motor_torque",
    "motor_current",
    "velocity_error",
    "torque_saturated",
)
#: every friction term of the drive off (config/ballscrew.yaml, drive.friction_*)
NO_FRICTION = (
    "--set",
    "drive.friction_preload_scale=0",
    "--set",
    "drive.friction_rolling=0",
    "--set",
    "drive.friction_viscous=0",
    "--set",
    "drive.friction_coulomb=0",
)
