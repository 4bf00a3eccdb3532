# expect: {file}:10: target: give either mass/damping/stiffness or numerator/denominator, not both
# schema: not structural (only the loader's checks catch it)
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 49, stiffness: 3000, numerator: [1], denominator: [1, 1]}
