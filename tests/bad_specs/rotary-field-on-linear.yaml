# expect: {file}:10: actuator.gear_ratio: unknown key for a linear actuator: 'gear_ratio' is a field of a rotary actuator
# schema: rejects
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
  gear_ratio: 10
target: {mass: 0.2, damping: 49, stiffness: 3000}
