# What a key left out of a study file (config/studies/*.yaml) or a dataset file
# (config/dataset_example.yaml) means: each default written once, here. Read where a file is
# loaded (ballscrew_ros/study/defaults.py) and checked as the file's own values are.
# Not here, because other files share them: ξ (position) is operating_point.DEFAULT_POSITION,
# a study's backend solvers/backend.DEFAULT_BACKEND, a dataset's output period
# simulate.DEFAULT_OUTPUT_PERIOD (a scenario's).
axis:
  rpm: 600                      # screw speed [1/min]: the feed follows geometry.lead
sweep:
  variable: omega               # omega [rad/s] | amplitude [N]
  refine: []                    # no finer grids
  max_change: 0.0               # 0: insert no points
  min_step: 5.0                 # inserted points down to this spacing
  directions: [up, down]
  steady_state: {discard_periods: 30, window_periods: 10, tolerance: 0.005, max_periods: 400}
  samples_per_period: 32
  spectrum_orders: 5.0          # waterfall up to 5 ω
time_history:
  discard: 0.0                  # s of start-up dropped
  output_period: null           # s between samples; null: every step
dataset:
  discard: 0.0                  # s of start-up dropped
  envelope_resolution: 2.5      # Hz, the envelope spectrum's bin
  backend: fast                 # a dataset is many runs, and the backends agree to 1e-9
