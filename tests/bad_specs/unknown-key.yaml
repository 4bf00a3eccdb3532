# expect: {file}:7: actuator.link_mas: unknown key; did you mean 'link_mass'?
# schema: rejects
actuator:
  spring_stiffness: 5500
  link_damping: 0
  motor_damping: 10
  link_mas: 0.2
  motor_mass: 0.45
  max_force: 22
target: {mass: 0.2, damping: 49, stiffness: 3000}
