# A small labelled fault dataset (ballscrew-dataset run config/dataset_example.yaml --out DIR):
# the perfect screw and a spall of each kind, at two speeds and two axial loads; 20 runs of
# 0.5 s at 10 kHz, under half a minute on one core. docs/tutorials/fault-dataset.md explains it.
name: spall_example
description: healthy screw and nut, screw and ball spalls at 600 and 1200 rpm, 0 and 2 kN
model: {integrator: {dt: 1.0e-5}}   # a partial parameter tree (config/ballscrew.yaml)
position: 0.5                       # ξ of the nut, held during each run: the nut centre at 0.5 m
duration: 0.5                       # s recorded ...
discard: 0.02                       # ... after this start-up [s]
output_period: 1.0e-4               # s between samples: 10 kHz
envelope_resolution: 2.5            # Hz, the bin of the envelope-spectrum features
faults:
  - {name: healthy}
  - name: nut_spall                 # the left nut section's groove, 1 mm long
    set: {spall_surface: [0], spall_angle: [1.0], spall_section: [0], spall_length: [1.0e-3]}
    severity_key: spall_depth
    severities: [5.0e-7, 2.0e-6]    # depth [m]
  - name: screw_spall               # on the screw turn under the nut's centre
    set: {spall_surface: [1], spall_angle: [1.0], spall_axial_position: [0.5],
          spall_length: [1.0e-3]}
    severity_key: spall_depth
    severities: [2.0e-6]
  - name: ball_spall                # ball 7 of the right section's circuit
    set: {spall_surface: [2], spall_ball: [7], spall_section: [1], spall_length: [1.0e-3]}
    severity_key: spall_depth
    severities: [2.0e-6]
speeds: {rpm: [600, 1200]}
loads: [0.0, 2000.0]                # F_z on the worktable [N]
seeds: [0]                          # imperfections.seed (the ball-diameter draw; σ = 0 here)
