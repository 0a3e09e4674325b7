# A rotary SEA of another scale than the paper's (benchmark plant, ILLUSTRATIVE values:
# a 100:1 geared joint), in spring coordinates: K [N m/rad], J_l [kg m^2], B_l [N m s/rad],
# N [rad/rad].  Continuous time; boxes three decades wide per gain (K_p, K_d, f_dob).
name: rotary-sea-bench
plant:
  kind: rotary
  J_m: 2.0e-5        # motor inertia [kg m^2]
  B_m: 1.0e-4        # motor damping [N m s/rad]
  J_l: 0.05          # load inertia [kg m^2]
  B_l: 0.5           # load damping [N m s/rad]
  K: 300.0           # spring stiffness [N m/rad]
  N: 0.01            # 1 / gear ratio [rad/rad]
controller:
  architecture: [none, dobm, dobt]
  feedforward: [zero, proposed]
  gain_convention: normalized
  q_damping: 1.0
  K_p: [0.01, 10]
  K_d: [0.0001, 0.1]
  f_dob_hz: [1, 1000]
  B_imp: 0.0
  K_imp: [0.0, 3.0e4]
safety:
  port: load
  margin: 0.0
objective: rendered_stiffness
