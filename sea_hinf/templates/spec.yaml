# A seahinf design spec: the paper's series elastic actuator (Table I) and a
# mass-spring-damper target. Check it with `seahinf validate THIS_FILE`, design it with
# `seahinf synth THIS_FILE --out out`. Every value is in SI units; every section but
# actuator and target is optional (the values below are the defaults). Sections that are
# commented out are off by default: remove the leading '# ' of a block to use it.
#
# name: my-actuator          # output folder name; defaults to this file's name
# description: what this design is for (free text, shown at the top of the report)

actuator:                    # the SEA of the paper's Fig. 1
  spring_stiffness: 5500     # k, N/m: the series spring
  link_damping: 0            # b_L, N/(m/s): output-side viscous damping
  motor_damping: 10          # b_m, N/(m/s): motor-side viscous damping
  link_mass: 0.2             # m_L, kg: output (link) mass
  motor_mass: 0.45           # m_m, kg: motor mass reflected to the spring
  max_force: 22              # N: largest motor force; sets the default W_u = 1/max_force
  spring_damping: 0          # b_s, N/(m/s): a damper parallel to the spring (SDEA)
# Or a rotary SEA (then targets, weights and reports are in rad, N m, N m/rad):
# actuator:
#   kind: rotary
#   spring_stiffness: 400    # N m/rad
#   link_inertia: 0.02       # kg m^2
#   motor_inertia: 3.3e-5    # kg m^2 at the motor shaft (reflected: times gear_ratio^2)
#   gear_ratio: 100          # motor turns per output turn
#   motor_damping: 1.0e-4    # N m s/rad at the motor shaft
#   link_damping: 0.01       # N m s/rad
#   max_torque: 40           # N m at the output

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
  gamma_min: 1.0e-6          # smallest gamma searched
  gamma_max: 1.0e+8          # largest gamma searched before giving up
  # passive: true            # deliver a passive controller (stable against every passive
  #                          # environment); environment: stable for the class below only
  # passive_objective: step  # or weighted: what the passive design minimizes

simulation:                  # the closed-loop test: a force step in F_ext
  step: 1.0                  # N
  duration: 0.3              # s
  samples: 3001              # time points
  settling_band: 0.02        # relative band for the settling time

environment:                 # passive environments m s^2 + b s + k the report checks
  mass: [0, 20]              # kg
  damping: [0, 100]          # N s/m
  stiffness: [0, 1.0e+6]     # N/m: up to a stiff wall
  mass_points: 21            # masses sampled (stiffness is checked exactly)
  damping_points: 5          # dampings sampled
  certify_stiffness: false   # at the loop rate: prove the stiffnesses between the samples

# requirements:              # pass/fail limits; a missed one makes synth and batch exit 1
#   max_gamma: 0.6           # verified closed-loop H-infinity norm
#   max_tracking_error: 0.08 # max |q - q_des| / desired deflection (0.08 = 8 %)
#   max_overshoot: 0.05      # relative
#   max_settling_time: 0.1   # s
#   max_peak_force: 22       # N (default: actuator.max_force, always checked)
#   passive: true            # rendered admittance F_ext -> link velocity positive real
#   coupled_stable: true     # stable against every environment of the class above
#   min_gain_margin: 6       # dB, the loop broken at the motor force
#   min_phase_margin: 45     # degrees
#   min_delay_margin: 0.003  # s: the loop delay it must survive
#   min_sample_rate: 20000   # Hz: the loop sampled at this rate must stay stable

# implementation:            # how the controller will run on hardware
#   reduce_to: 5             # states to keep (or reduction_tolerance: 1.05)
#   control_rate_hz: 50000   # Hz: discretize and check the sampled loop
#   discretization: tustin   # or zoh
#   c_header: true           # write controller.h (needs control_rate_hz)
#   design: sampled          # or discretize (default): design in discrete time at
#                            # control_rate_hz for the ZOH-sampled SEA (slow loops)
#   computation_delay: 1     # samples from reading the sensors to applying the force
#   encoder_resolution: 1.0e-6  # m per count (or one per sensor): noise q/sqrt(12)
#                            # unless synthesis.sensor_noise is given (delete the line above
#                            # to use it); force noise in the report
#   anti_windup: true        # observer form fed the applied (clipped) force: for steps that
#                            # saturate; controller.h's step then takes u_applied

# uncertainty:               # relative parameter tolerances for a robustness check
#   spring_stiffness: 0.1    # +-10 % (also link_mass, motor_mass, link_damping, ...)
#   motor_mass: 0.1
#   samples: 50              # random actuators besides the box's corners
#   seed: 0

# baseline:                  # the passivity-based controller seahinf compare runs
#   inertia_ratio: 0.1       # B_theta / m_m left by the torque feedback
#   damping_gain: 236        # D_theta, N/(m/s); default: match the target's damping
