# Moving the worktable away from the fixed bearing: displacement grows, the main resonance
# falls (8-DOF linearised ~2990 / 2400 / 2070 rad/s at ξ = 0.25 / 0.5 / 0.75).
name: nut_position
description: >
  Amplitude–frequency curves at nut positions ξ = 0.25, 0.5, 0.75 (8-DOF model, A_z = 1 kN,
  600 rpm).
kind: sweep
model:
  integrator: {dt: 1.0e-5}
axis: {position: 0.5, screw_speed_rpm: 600}
load: {force: 0.0, amplitude: 1000.0}
vary:
  key: axis.position
  values: [0.25, 0.5, 0.75]
  labels: ["ξ = 0.25", "ξ = 0.5", "ξ = 0.75"]
sweep:
  variable: omega
  start: 1700.0
  stop: 3400.0
  step: 50.0
  refine:                   # finer grids near the main resonances (~2070, 2400, 2990 rad/s)
    - {start: 1950.0, stop: 2150.0, step: 10.0}
    - {start: 2300.0, stop: 2450.0, step: 10.0}
    - {start: 2850.0, stop: 3100.0, step: 10.0}
  max_change: 0.2
  min_step: 5.0
  directions: [up, down]
