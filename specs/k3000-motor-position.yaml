# The paper's k_des = 3000 N/m target (Fig. 6) with the motor encoder as the only sensor
# (a collocated SEA without a link encoder). It synthesizes: the motor position sees every
# mode through the spring, but the link is matched only through the model, so gamma and the
# tracking error are clearly worse than with both encoders.
name: k3000-motor-position
description: Paper Fig. 6 target measured by the motor encoder only.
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
  sense: [motor_position] # W_sense: motor encoder only
synthesis:
  sensor_noise: 1.0e-6   # m, per sensor: regularizes the singular problem
  gamma_tolerance: 1.0e-4
  backoff: 0.01          # final design 1 % above the optimum
simulation:
  step: 1.0              # N
  duration: 0.3          # s
