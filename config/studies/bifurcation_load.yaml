# A bifurcation-style plot over the load: the amplitude A_z of the harmonic load is stepped
# at a fixed ω just above the single-DOF resonance, continuing from the previous state; the
# Poincaré points of z_w show the jump between the low and the high branch.
name: bifurcation_load
description: >
  Single-DOF model at ω = 4700 rad/s, A_z stepped 1–6 kN up and down; Poincaré section of z_w
  once per excitation period against A_z.
kind: sweep
model:
  integrator: {dt: 1.0e-5}
  shaft: {deformable: false}
axis: {position: 0.5, screw_speed_rpm: 600}
load: {force: 0.0, amplitude: 1000.0, omega: 4700.0}
sweep:
  variable: amplitude
  start: 1000.0
  stop: 6000.0
  step: 250.0
  max_change: 0.15
  min_step: 50.0
  directions: [up, down]
