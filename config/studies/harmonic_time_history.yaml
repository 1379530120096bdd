# Time histories under the harmonic axial load A sin(100 t) (the paper's harmonic figures):
# the amplitude is almost the constant-load displacement, and the spectrum shows a small 3f
# component (MODEL.md §8: H3/H1 ≈ 0.7 % at 5 kN, ≈ 0.01 % at 1 kN). Two load periods of
# start-up are discarded so the 2400 rad/s mode's start transient has died out.
name: harmonic_time_history
description: >
  z_w under A_z sin(100 t) with A_z = 1 and 5 kN (8-DOF, ξ = 0.5, 600 rpm): time history,
  phase portrait, Poincaré section (once per load period) and spectrum.
kind: time_history
model:
  integrator: {dt: 1.0e-5}
axis: {position: 0.5, screw_speed_rpm: 600}
load: {force: 0.0, amplitude: 5000.0, omega: 100.0}
vary:
  key: load.amplitude
  values: [1000.0, 5000.0]
  labels: ["A = 1 kN", "A = 5 kN"]
time_history:
  duration: 0.1885          # three load periods
  discard: 0.1257           # two load periods
  output_period: 2.0e-5
