# expect: {file}:3: actuator.max_force: required field is missing
# schema: rejects
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
target: {mass: 0.2, damping: 49, stiffness: 3000}
