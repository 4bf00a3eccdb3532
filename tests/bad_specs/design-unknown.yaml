# expect: {file}:13: implementation.design: 'sample' is not allowed; expected 'discretize' or 'sampled'
# schema: rejects
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 49, stiffness: 3000}
implementation:
  control_rate_hz: 1000
  design: sample
