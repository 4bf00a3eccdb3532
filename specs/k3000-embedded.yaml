# The paper's k_des = 3000 N/m case (Fig. 6) prepared for hardware: the smallest order
# whose verified norm is within 5 % of the full order's is kept (the report's table shows
# what every order costs), discretized at a 50 kHz loop rate and exported as a C header; its robustness to a +-10 % spring, +-20 % link mass,
# +-10 % motor mass and +-30 % motor damping is checked on 16 corners and 50 random draws.
name: k3000-embedded
description: Paper Fig. 6 target, reduction within 5 %, sampled at 50 kHz, with tolerances.
actuator:                # Table I, SI units
  spring_stiffness: 5500 # N/m
  link_damping: 0        # N/(m/s)
  motor_damping: 10      # N/(m/s)
  link_mass: 0.2         # kg
  motor_mass: 0.45       # kg
  max_force: 22          # N
target:                  # P_des = 1/(m s^2 + b s + k), F_ext -> link position
  mass: 0.2              # kg
  damping: 49            # N/(m/s)
  stiffness: 3000        # N/m
implementation:
  reduction_tolerance: 1.05 # smallest order with norm <= 1.05 x full (or reduce_to: N)
  control_rate_hz: 50000 # Hz
  discretization: tustin # or zoh
  c_header: true         # writes controller.h
uncertainty:             # relative tolerances (0.1 = +-10 %)
  spring_stiffness: 0.1
  link_mass: 0.2
  motor_mass: 0.1
  motor_damping: 0.3
  samples: 50
  seed: 0
