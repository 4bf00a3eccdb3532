# The paper's Fig. 6 case (k_des 3000 N/m) delivered passive: the hard case of issue 17, a
# target at about half the series spring's stiffness (5500 N/m), where passivity costs
# tracking (no causal controller renders a stiffness above the spring's passively: IEEE
# Transactions on Haptics 2023, doi 10.1109/TOH.2023.3260063).
# The step objective is the one the issue judges it by. Measured (seahinf synth, Dec 2026):
# passive, 48.97 % step error, peak force 1.75 N, stable on all 27 actuators within +-10 %
# of motor mass, spring and link mass (by construction; passive on 3 of them: see report.md),
# against the baseline's 51.9 % and the unconstrained H-infinity design's 6.5 % (which is not
# stable against stiff light walls).
name: k3000-passive
description: Paper Fig. 6 target (k_des = 3000 N/m) with a passive controller (synthesis.passive).
actuator:                # Table I, SI units
  spring_stiffness: 5500 # N/m
  link_damping: 0        # N/(m/s)
  motor_damping: 10      # N/(m/s)
  link_mass: 0.2         # kg
  motor_mass: 0.45       # kg
  max_force: 22          # N
target:                  # P_des = 1/(m s^2 + b s + k), F_ext -> link position
  mass: 0.2              # kg
  damping: 49             # N/(m/s)
  stiffness: 3000 # N/m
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
  passive_objective: step  # the step error: the weighted norm tracks badly near k
simulation:
  step: 1.0              # N
  duration: 0.3          # s
