# Default parameters of the ball-screw model (MODEL.md §1, Table 1 of Liu et al.).
# SI units unless the key says otherwise (`_deg`). Every [C] choice of MODEL.md is a key here.
# Load with ballscrew_ros.params.load_params(); change any key with `--set dotted.key=value`.
geometry:
  table_mass: 58.0              # m, worktable + nut [kg]                         [P]
  lead: 0.016                   # P_h, lead = pitch, single start [m]             [P]
  screw_length: 1.0             # L [m]                                            [P]
  pitch_radius: 0.021           # r_p [m]                                          [P]
  ball_radius: 0.00357          # r_b [m]                                          [P]
  screw_groove_radius: 0.00371  # r_s [m] (conformity 0.5196)                      [P]
  nut_groove_radius: 0.00371    # r_n [m]                                          [P]
  loaded_turns: 2.5             # n_c, loaded turns per nut section                [P]
  balls_per_section: 46         # N, used for the preload share Q0                 [P]
  contact_angle_deg: 45.0       # α0, initial contact angle [deg]                  [P]
  section_spacing_leads: 3.0    # right section starts this many leads after the left  [C]
  section_start: -0.044         # z_L0, left section start about O2 [m]           [C]
  phase_right: 0.0              # phase_R, right-section ball phase offset [rad]  [C]
material:
  youngs_modulus: 206.0e+9      # E [Pa]                                           [P]
  poisson_ratio: 0.3            # ν                                                [P]
  density: 7850.0               # ρ, steel, for the shaft equivalent masses [kg/m³] [C]
preload:                        # give ONE of the two (a file or --set giving one replaces the other)
  axial_preload: 1690.0         # F_p, double-nut position preload [N]            [P]
  interference: null            # δ0, the preload as the normal approach of every ball [m];
                                # with contact.stiffness_scale ≠ 1 δ0 stays and F_p follows
contact:
  hertz_method: exact           # exact (elliptic integrals) | hamrock_brewe      [S]
  stiffness_scale: 1.0          # multiplies the Hertz constant K of every ball (softer real
                                # contacts; fitted by `ballscrew-calibrate static`)   [C]
  slip_factor: 1.0              # scales the ball-centre speed ω_m (1 = pure rolling; calibrated)
recirculation:
  transition_length: 0.00714    # l_t [m]; 0 = abrupt loading and unloading       [C]
  release: own                  # own: w(ψ)·δ_i | neighbour: paper's δ_1 / δ_N scaling  [C]
shaft:
  deformable: true              # false = the paper's single-DOF axial model (rigid shaft, z_w only)
  diameter: 0.040               # d, for EA and EI [m]                            [C]
  support: fixed_pinned         # fixed_pinned | pinned_pinned | fixed_free       [C]
  masses: rayleigh              # rayleigh (from the static deflection shapes) | given
  mass_axial: 6.58              # m_sz [kg], used when masses = given
  mass_lateral: 4.40            # m_sx = m_sy [kg], used when masses = given
  inertia_tilt: 0.0942          # J_s [kg·m²], used when masses = given
damping:
  zeta: 0.05                    # ζ, sets c_z = 2ζ√(k_eq m) at the start position   [C]
  radial_ratio: 1.0             # c_x = c_y = radial_ratio · c_z                  [C]
  rotational_ratio: 0.01        # c_θ = rotational_ratio · c_z                    [P]
integrator:
  dt: 1.0e-6                    # Δt, Newmark step [s]                             [P]
  beta: 0.25                    # β (average acceleration)                        [C]
  gamma: 0.5                    # γ                                               [C]
  tol_displacement: 1.0e-9      # Err, max |Δq| of the last Newton correction [m] [P]
  tol_residual: 1.0e-8          # ‖R‖∞ ≤ tol_residual · (F_p + |F_e|) [–]
  max_iterations: 25            # Newton iterations before a step is retried with substeps
  max_halvings: 6               # substep halvings before a run fails
  tangent_refresh: 0            # fast path only: 0 = exact-tangent Newton (the paper's method);
                                # N > 0 keeps the Newton factor N steps (modified Newton, residual
                                # still checked every step): 0.8 against 1.2 µs/step, equal to
                                # 5e-10 relative at dt = 1e-6 s, 1e-7 at dt = 1e-5 s
drive:                          # the drive behind the screw (docs/model.md "Drive")
  model: kinematic              # kinematic: the nut travel is imposed (the paper's assumption) |
                                # servo: motor rotor + screw rotation are DOFs, the motor drives
  motor_inertia: 1.5e-3         # J_m, rotor [kg·m²]: a 3 kW-class AC servo motor (10–20 kg·cm²)
  coupling_stiffness: 1.5e+4    # k_c, bellows/disc coupling of a 40 mm screw [N·m/rad]
  coupling_damping: 0.1         # c_c [N·m·s/rad]: ≈ 2 % of critical in the torsional mode
  torque_limit: 30.0            # T_max, peak torque of the motor [N·m]
  torque_constant: 1.5          # K_t [N·m/A]: current = torque / K_t
  friction_preload_scale: 1.0   # preload drag T_p = scale·0.05·tan(λ)^-½·F_p·P_h/2π (THK); 0 = off
  friction_rolling: 0.005       # μ, rolling friction of the screw: η = (1 − μ tan λ)/(1 + μ/tan λ)
  friction_viscous: 5.0e-4      # c_v, viscous torque at the motor [N·m·s/rad]; 0 = off
  friction_coulomb: 0.1         # T_c, Coulomb torque at the motor (bearings, seals) [N·m]; 0 = off
  friction_smoothing: 0.1       # ω_ε [rad/s]: friction torques go as tanh(ω/ω_ε) through standstill
imperfections:                  # the imperfect screw (docs/model.md "Imperfections"); all off
  ball_diameter_deviation: null # Δd_i [m], one per ball of a circuit (loaded + return); the
                                # balls keep theirs through recirculation; each section's circuit
  ball_diameter_sigma: 0.0      # or σ of Δd [m] drawn with `seed` (G5 ≈ 1.3e-7); 0 = off
  seed: 0                       # seed of the σ draw (one draw per section's circuit)
  balls_per_circuit: 0          # balls of a circuit for the σ draw; 0 = the ball slots per section
  preload_loss_per_km: 0.0      # preload lost per km of nut travel [fraction/km]; 0 = off
  preload_schedule_km: null     # or a schedule: travel of its points [km] ...
  preload_schedule_fraction: null  # ... and the preload fraction there (linear between, held
                                # beyond the ends)
  initial_travel_km: 0.0        # nut travel before the run [km] (the screw's wear state at t = 0)
  lead_error_position: null     # lead-error table: positions from the fixed end [m] (increasing) ...
  lead_error: null              # ... and the cumulative lead error e there [m] (a laser
                                # calibration; linear between, held beyond the ends)
  screw_waviness_order: null    # screw-groove waviness w = Σ a cos(kφ + p) round the screw
  screw_waviness_amplitude: null  # (every turn alike): orders k [lobes/turn, whole], amplitudes
  screw_waviness_phase: null    # a [m], phases p [rad] (null: 0); the groove raised toward the ball
  nut_waviness_order: null      # nut-groove waviness, φ the angle round the nut: orders ...
  nut_waviness_amplitude: null  # ... amplitudes [m] ...
  nut_waviness_phase: null      # ... and phases [rad] (null: 0)
  spall_surface: null           # spalls, parallel lists with one entry per spall (a ROS parameter
                                # holds no list of mappings): surface codes 0 nut, 1 screw, 2 ball
  spall_depth: null             # ... depth D [m] ...
  spall_length: null            # ... length L along the groove [m] (ball: along its rolling circle)
  spall_angle: null             # ... angle round the nut (nut) or screw (screw) [rad] (null: 0)
  spall_axial_position: null    # ... screw: position from the fixed end whose turn holds it [m]
  spall_section: null           # ... nut, ball: section 0 left, 1 right (null: 0) ...
  spall_ball: null              # ... ball: its number in the circuit (the ball identity)
