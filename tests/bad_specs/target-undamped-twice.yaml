# expect: {file}:10: target: transfer function is not stable (poles on the imaginary axis at +-122.474j); all poles must have negative real part
# schema: not structural (only the loader's checks catch it)
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target:
  numerator: [1]
  denominator: [0.04, 0, 1200, 0, 9.0e6]  # (0.2 s^2 + 3000)^2: a double pair on the axis
