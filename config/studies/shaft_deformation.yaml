# With and without shaft deformation (MODEL.md §8): the deformable shaft gives the larger
# displacement and the lower main resonance (8-DOF ~2400 rad/s against the rigid-shaft
# single-DOF ~4370 rad/s).
name: shaft_deformation
description: >
  Amplitude–frequency curves with the shaft's deformation (8-DOF) and without it (single-DOF
  axial model), A_z = 1 kN, ξ = 0.5, 600 rpm.
kind: sweep
model:
  integrator: {dt: 1.0e-5}
axis: {position: 0.5, screw_speed_rpm: 600}
load: {force: 0.0, amplitude: 1000.0}
cases:
  - label: with shaft deformation (8-DOF)
    set: {shaft.deformable: true}
  - label: without shaft deformation (single-DOF)
    set: {shaft.deformable: false}
sweep:
  variable: omega
  start: 1800.0
  stop: 5200.0
  step: 100.0
  refine:                   # finer grids near the two main resonances
    - {start: 2250.0, stop: 2500.0, step: 10.0}
    - {start: 3950.0, stop: 4450.0, step: 10.0}
  max_change: 0.2
  min_step: 10.0
  directions: [up]
