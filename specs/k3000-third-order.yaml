# A third-order desired impedance: the paper's k_des = 3000 N/m mass-spring-damper
# (Fig. 6) with its compliance rolled off above 200 rad/s by an extra pole,
# P_des = 1/((0.2 s^2 + 49 s + 3000)(0.005 s + 1)). The paper stresses that the framework
# does not limit the desired model's order; the passivity-based baseline cannot render it.
name: k3000-third-order
description: Third-order desired impedance, the Fig. 6 target with an extra pole at 200 rad/s.
actuator:                # Table I, SI units
  spring_stiffness: 5500 # N/m
  link_damping: 0        # N/(m/s)
  motor_damping: 10      # N/(m/s)
  link_mass: 0.2         # kg
  motor_mass: 0.45       # kg
  max_force: 22          # N
target:                  # P_des = 1/((0.2 s^2 + 49 s + 3000)(0.005 s + 1)), F_ext -> q
  numerator: [1]
  denominator: [0.001, 0.445, 64, 3000]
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
simulation:
  step: 1.0              # N
  duration: 0.3          # s
