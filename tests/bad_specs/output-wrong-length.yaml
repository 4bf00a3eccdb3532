# expect: {file}:12: weights.output: W_out must be 4 numbers over [theta, theta_dot, q, q_dot], got [0, 0, 1]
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
  output: [0, 0, 1]
