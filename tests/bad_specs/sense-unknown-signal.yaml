# expect: {file}:12: weights.sense: unknown signal 'lnk_position'; did you mean 'link_position'?
# schema: rejects
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 49, stiffness: 3000}
weights:
  sense: [motor_position, lnk_position]
