# The paper's Fig. 5 case (k_des 300 N/m) delivered passive: the rendered admittance F_ext ->
# link velocity is positive real, so the actuator is stable against every passive environment
# (the unconstrained H-infinity design of paper-k300 is not: stiff light walls). The weighted
# objective, a close match at a small price: measured (seahinf synth, Dec 2026) verified norm
# 0.1061 against the optimum's 0.1052, 0.51 % step error against the baseline's 0.52 % and
# H-infinity's 0.49 %.
name: k300-passive
description: Paper Fig. 5 target (k_des = 300 N/m) with a passive controller (synthesis.passive).
actuator:                # Table I, SI units
  spring_stiffness: 5500 # N/m
  link_damping: 0        # N/(m/s)
  motor_damping: 10      # N/(m/s)
  link_mass: 0.2         # kg
  motor_mass: 0.45       # kg
  max_force: 22          # N
target:                  # P_des = 1/(m s^2 + b s + k), F_ext -> link position
  mass: 0.2              # kg
  damping: 15            # N/(m/s)
  stiffness: 300 # N/m
weights:                 # the paper's Section III-A choices (these are the defaults)
  # control (W_u, 1/N) omitted: defaults to 1/max_force = 1/22
  external: 1.0          # W_ext
  error:                 # W_error = dc_gain_factor * k_des / (s/cutoff + 1)
    dc_gain_factor: 100
    cutoff: 10           # rad/s
  output: link_position  # W_out = [0 0 1 0]
  sense: [1, 0, 1, 0]    # W_sense: motor and link position
synthesis:
  sensor_noise: 1.0e-6   # m, per sensor: regularizes the singular problem
  gamma_tolerance: 1.0e-4
  backoff: 0.01          # final design 1 % above the optimum
  passive: true          # deliver the passive controller (the optimum stays in the report)
  passive_objective: weighted
simulation:
  step: 1.0              # N
  duration: 0.3          # s
implementation:          # the passive controller's fastest pole is near 2.2e4 rad/s
  control_rate_hz: 50000 # Hz: discretized and checked in the sampled loop
  c_header: true         # controller.h, the discrete passive controller
environment:             # the contacts the coupled-stability checks cover
  # At 50 kHz with one sample of computation delay the discretized passive controller is
  # not stable against undamped walls (spectral radius 1.0000025 at 0 kg, 1.65e5 N/m: growth
  # 0.12 1/s; continuous, it is). Every real contact dissipates a little: from 0.1 N s/m up
  # the loop that runs is stable against the whole class (measured, Dec 2026).
  damping: [0.1, 100]    # N/(m/s)
requirements:            # what the passive design promises, checked on the delivered one
  max_gamma: 0.12        # verified weighted norm (the unconstrained optimum: 0.105)
  max_tracking_error: 0.0052  # no worse than the passivity-based baseline (0.52 %)
  coupled_stable: true   # the environment class, also in the loop that runs at 50 kHz
  # No `passive: true`: it is held on the loop that runs too, and that loop is not passive.
  # The continuous controller is positive real (the exact test, report.json's `passive`),
  # but held, sampled and one sample late at 50 kHz its admittance draws energy: min eig
  # -1.6e-6 (m/s)/N at 938 rad/s (report.json `passivity_at_rate`; -9e-8 still at 200 kHz
  # without delay: the design has no margin for the hold's lag).
