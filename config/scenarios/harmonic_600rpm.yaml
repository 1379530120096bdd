# The paper's time-history case (Figs. 7–16 kind): 600 rpm, F_z = 5000 N + 5000 N sin(100 t),
# nut at mid-span, ξ held constant as in the paper.
# Run: ballscrew-sim run --scenario config/scenarios/harmonic_600rpm.yaml --out runs/harmonic
rpm: 600
force: [0, 0, 5000]          # N
excitation:
  amplitude: [0, 0, 5000]    # N
  omega: 100                 # rad/s
position: 0.5                # ξ
duration: 0.2                # s
dt: 1.0e-6                   # s (the paper's step)
fixed_position: true
params:                      # any group.key of config/ballscrew.yaml
  preload:
    axial_preload: 1690
