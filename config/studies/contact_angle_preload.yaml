# Growing initial contact angle or preload: displacement falls, the main resonance rises.
name: contact_angle_preload
description: >
  Amplitude–frequency curves for initial contact angles 40°, 45°, 50° and preloads 1200, 1690,
  2500 N (8-DOF model, ξ = 0.5, A_z = 1 kN, 600 rpm).
kind: sweep
model:
  integrator: {dt: 1.0e-5}
axis: {position: 0.5, screw_speed_rpm: 600}
load: {force: 0.0, amplitude: 1000.0}
cases:
  - {label: "α0 = 40°", set: {geometry.contact_angle_deg: 40.0}}
  - {label: "α0 = 45°, F_p = 1690 N", set: {geometry.contact_angle_deg: 45.0}}
  - {label: "α0 = 50°", set: {geometry.contact_angle_deg: 50.0}}
  - {label: "F_p = 1200 N", set: {preload.axial_preload: 1200.0}}
  - {label: "F_p = 2500 N", set: {preload.axial_preload: 2500.0}}
sweep:
  variable: omega
  start: 1900.0
  stop: 2900.0
  step: 50.0
  refine:                   # finer grid near the main resonances
    - {start: 2200.0, stop: 2600.0, step: 10.0}
  max_change: 0.2
  min_step: 5.0
  directions: [up]
