# Time histories of z_w over two ball periods (600 rpm: f_bp ≈ 81.5 Hz) under the constant
# axial load F_z = 5 kN, with and without shaft deformation (the paper's Figs. 7–12): two
# fluctuations per ball period, up when the last ball leaves the exit transition and down when
# the next one enters; the deformable shaft adds F L/(2EA) to the displacement.
name: time_history
description: >
  Worktable axial displacement under a constant 5 kN load over two ball periods, 8-DOF and
  single-DOF (rigid shaft), ξ = 0.5, 600 rpm.
kind: time_history
model:
  integrator: {dt: 1.0e-5}
axis: {position: 0.5, screw_speed_rpm: 600}
load: {force: 5000.0}
cases:
  - {label: "with shaft deformation", set: {shaft.deformable: true}}
  - {label: "rigid shaft (single-DOF)", set: {shaft.deformable: false}}
time_history:
  duration: 0.0246          # two ball periods
  discard: 0.1              # start-up transient of the lightly damped modes
  output_period: 1.0e-5
