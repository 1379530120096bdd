# Jumps and hysteresis of the single-DOF model (rigid shaft: z_w on the nut's contact stiffness
# alone, shaft.deformable: false) under a harmonic axial load of 3 and 5 kN (MODEL.md §8:
# up and down sweeps differ over about 4580–4930 rad/s at 3 kN and 4790–5450 rad/s at 5 kN).
# Damping: the axis' own c_z = 14.3 kN·s/m (ζ = 0.05 on k_eq with the shaft in series), the same
# dampers as the 8-DOF model; the ranges above were found with it.
name: jump_single_dof
description: >
  Stepped-sine sweeps up and down of the rigid-shaft single-DOF model, A_z = 3 and 5 kN,
  600 rpm, ξ = 0.5; each point continues from the previous one's state.
kind: sweep
model:
  integrator: {dt: 1.0e-5}
  shaft: {deformable: false}
axis: {position: 0.5, screw_speed_rpm: 600}
load: {force: 0.0, amplitude: 3000.0}
vary:
  key: load.amplitude
  values: [3000.0, 5000.0]
  labels: ["A = 3 kN", "A = 5 kN"]
sweep:
  variable: omega
  start: 4000.0
  stop: 5800.0
  step: 50.0
  max_change: 0.15          # insert points where the amplitude changes by > 15 % …
  min_step: 5.0             # … down to 5 rad/s (the hysteresis loops are 10–20 rad/s wide)
  directions: [up, down]
  steady_state: {discard_periods: 30, window_periods: 10, tolerance: 0.005, max_periods: 400}
