# Amplitude–frequency curves of the 8-DOF model at ξ = 0.5 for growing harmonic axial loads:
# hardening from 3 kN (the peak moves from the linear ~2400 rad/s to ~2520 rad/s at 7 kN).
name: amplitude_frequency_load
description: >
  Worktable z amplitude against excitation frequency for A_z = 1, 3, 5, 7 kN (8-DOF model,
  ξ = 0.5, 600 rpm), stepped-sine sweeps up and down with a finer grid near the peak.
kind: sweep
model:
  integrator: {dt: 1.0e-5}
axis: {position: 0.5, screw_speed_rpm: 600}
load: {force: 0.0, amplitude: 1000.0}
vary:
  key: load.amplitude
  values: [1000.0, 3000.0, 5000.0, 7000.0]
  labels: ["A = 1 kN", "A = 3 kN", "A = 5 kN", "A = 7 kN"]
sweep:
  variable: omega
  start: 1800.0
  stop: 3000.0
  step: 50.0
  refine:
    - {start: 2350.0, stop: 2600.0, step: 10.0}
  max_change: 0.2
  min_step: 5.0
  directions: [up, down]
