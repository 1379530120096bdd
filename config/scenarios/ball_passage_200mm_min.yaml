# Ball passage at 200 mm/min under a constant 5 kN axial load (MODEL.md §8: 1.6967 Hz).
# Run: ballscrew-sim run --scenario config/scenarios/ball_passage_200mm_min.yaml --out runs/bp
feed_mm_min: 200
force: [0, 0, 5000]
position: 0.5
duration: 3.6                # s, about six ball periods
dt: 5.0e-5                   # s; the 1.7 Hz passage needs no finer step
output_period: 5.0e-4
fixed_position: true
