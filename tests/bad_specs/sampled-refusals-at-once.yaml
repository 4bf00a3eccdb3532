# expect: {file}:14: implementation.design: sampled cannot yet be combined with requirements.min_sample_rate, synthesis.passive: true, implementation.anti_windup (each assumes a continuous controller; use design: discretize for them; synthesis.passive: environment is accepted with design: sampled, and requirements.passive: true holds its loop to passivity at the rate)
# schema: not structural (only the loader's checks catch it)
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 49, stiffness: 3000}
synthesis: {passive: true}
implementation:
  control_rate_hz: 1000
  design: sampled
  c_header: true
  reduce_to: 4
  anti_windup: true
requirements: {passive: true, min_sample_rate: 2000}
