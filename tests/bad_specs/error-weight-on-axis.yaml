# expect: {file}:12: weights.error: transfer function is not stable (poles on the imaginary axis at +-1j, +-5j); all poles must have negative real part
# schema: not structural (only the loader's checks catch it)
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 49, stiffness: 3000}
weights:
  error:
    numerator: [300000]
    denominator: [1, 0, 26, 0, 25]  # (s^2 + 1)(s^2 + 25): poles on the axis
