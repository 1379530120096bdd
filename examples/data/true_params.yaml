# the parameters the sample data was made with (the rest: config/ballscrew.yaml)
contact:
  stiffness_scale: 0.85
damping:
  zeta: 0.03
preload:
  axial_preload: 2000.0
