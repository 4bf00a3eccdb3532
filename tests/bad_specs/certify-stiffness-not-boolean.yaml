# expect: {file}:12: environment.certify_stiffness: expected true or false, got 'yes please'
# schema: rejects
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 49, stiffness: 3000}
environment:
  certify_stiffness: yes please
