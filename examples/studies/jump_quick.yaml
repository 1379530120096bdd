# A small jump study for a first run on a Dask cluster (docs: tutorials/dask-study.md): the
# rigid-shaft single-DOF model at A_z = 5 kN, swept up and down over the hysteresis loop on a
# coarse grid (config/studies/jump_single_dof.yaml is the full study).
name: jump_quick
description: >
  Stepped-sine sweep up and down of the rigid-shaft single-DOF model, A_z = 5 kN, 600 rpm,
  ξ = 0.5, on a coarse grid: two tasks, one per direction.
kind: sweep
model:
  integrator: {dt: 1.0e-5}
  shaft: {deformable: false}
axis: {position: 0.5, screw_speed_rpm: 600}
load: {force: 0.0, amplitude: 5000.0}
sweep:
  variable: omega
  start: 4600.0
  stop: 5600.0
  step: 100.0
  directions: [up, down]
  steady_state: {discard_periods: 30, window_periods: 10, tolerance: 0.005, max_periods: 200}
