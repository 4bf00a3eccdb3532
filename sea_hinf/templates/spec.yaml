# A seahinf design spec: the paper's series elastic actuator (Table I) and a
# mass-spring-damper target. Check it with `seahinf validate THIS_FILE`, design it with
# `seahinf synth THIS_FILE --out out`. Every value is in SI units; every section but
# actuator and target is optional (the values below are the defaults).
#
# name: my-actuator          # output folder name; defaults to this file's name

description: Paper actuator (Table I) rendering 1/(0.2 s^2 + 49 s + 3000).

actuator:                    # the SEA of the paper's Fig. 1
  spring_stiffness: 5500     # k, N/m: the series spring
  link_damping: 0            # b_L, N/(m/s): output-side viscous damping
  motor_damping: 10          # b_m, N/(m/s): motor-side viscous damping
  link_mass: 0.2             # m_L, kg: output (link) mass
  motor_mass: 0.45           # m_m, kg: motor mass reflected to the spring
  max_force: 22              # N: largest motor force; sets the default W_u = 1/max_force

target:                      # desired impedance P_des = 1/(m s^2 + b s + k), F_ext -> q
  mass: 0.2                  # m_des, kg
  damping: 49                # b_des, N/(m/s)
  stiffness: 3000            # k_des, N/m (stiffer targets are matched less closely)
  # Or any proper, stable transfer function F_ext (N) -> link position (m), instead:
  # numerator: [1]
  # denominator: [0.001, 0.3, 60, 3000]

weights:                     # the paper's Section III-A choices
  # control: 0.04545         # W_u, 1/N: raise for less motor force, lower for closer match
  external: 1.0              # W_ext: scale of F_ext
  error:                     # W_error = dc_gain_factor * k_des / (s/cutoff + 1)
    dc_gain_factor: 100      # raise for tighter static matching
    cutoff: 10               # rad/s: raise to match over a wider band
  output: link_position      # W_out: the signal compared with P_des ([0, 0, 1, 0])
  sense: [motor_position, link_position]  # W_sense: measured signals ([1, 0, 1, 0])

synthesis:
  sensor_noise: 1.0e-6       # m per sensor: smaller = closer match, faster controller
  gamma_tolerance: 1.0e-4    # relative width of the optimum's bracket
  backoff: 0.01              # final controller 1 % above the optimal gamma

simulation:                  # the closed-loop test: a force step in F_ext
  step: 1.0                  # N
  duration: 0.3              # s
