# expect: {file}:15: implementation.design: sampled cannot yet be combined with synthesis.passive: true (each assumes a continuous controller; use design: discretize for them; synthesis.passive: environment is accepted with design: sampled, and requirements.passive: true holds its loop to passivity at the rate)
# schema: not structural (only the loader's checks catch it)
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 15, stiffness: 300}
synthesis:
  passive: true
implementation:
  control_rate_hz: 10000
  design: sampled
