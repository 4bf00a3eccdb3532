# expect: {file}:10: target.damping: expected a number, got 'fast'
# schema: rejects
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: fast, stiffness: 3000}
