# expect: {file}:12: implementation.anti_windup: expected true or false, got 'yes' (a quoted value is text: write it without quotes)
# schema: rejects
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mass: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 49, stiffness: 3000}
implementation:
  anti_windup: "yes"
