# expect: {file}:13: synthesis.passive_objective: 'fast' is not allowed; expected 'step' or 'weighted'
# schema: rejects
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
  passive_objective: fast
