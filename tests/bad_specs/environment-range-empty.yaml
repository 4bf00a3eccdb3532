# expect: {file}:14: environment.stiffness: the range [1e+06, 0] is empty (low > high)
# schema: not structural (only the loader's checks catch it)
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 49, stiffness: 3000}
environment:
  mass: [0, 20]
  damping: [0, 100]
  stiffness: [1.0e+6, 0]
