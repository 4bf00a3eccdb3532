# expect: {file}:13: requirements.min_phase_margin: must be <= 180, got 400 (degrees: no loop has a larger phase margin)
# schema: rejects
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 49, stiffness: 3000}
requirements:
  min_gain_margin: 6
  min_phase_margin: 400
