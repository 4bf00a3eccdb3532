# expect: {file}:7: actuator.link_mass: expected a number, got '0.2' (a quoted value is text: write it without quotes)
# schema: rejects
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: "0.2"
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 49, stiffness: 3000}
