# The paper's k_des = 3000 N/m target (Fig. 6) with only the spring deflection theta - q
# measured (a force/torque sensor). This CANNOT be designed, and seahinf says why: the
# deflection does not change when motor and link move together, so the actuator's
# rigid-body position (the mode at s = 0) is invisible and no controller can hold the
# link at a stiffness from this measurement. Add motor_position (see
# k3000-deflection-and-motor.yaml) or link_position.
name: k3000-spring-deflection
description: Paper Fig. 6 target with only a spring-deflection (torque) sensor, which cannot work.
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
  sense: [spring_deflection] # W_sense: deflection only (undetectable, fails)
synthesis:
  sensor_noise: 1.0e-6   # m, per sensor: regularizes the singular problem
  gamma_tolerance: 1.0e-4
  backoff: 0.01          # final design 1 % above the optimum
simulation:
  step: 1.0              # N
  duration: 0.3          # s
