# A linear ball-screw SEA of another scale than the paper's (benchmark plant, ILLUSTRATIVE
# values: 5 mm lead screw, so N = 0.005 / (2 pi) m/rad), in spring coordinates (SI):
# K [N/m], J_l [kg], B_l [N s/m].  Continuous time; boxes three decades wide per gain.
name: ballscrew-sea-bench
plant:
  J_m: 3.0e-5        # motor + screw inertia [kg m^2]
  B_m: 1.0e-4        # motor damping [N m s/rad]
  J_l: 2.0           # load mass [kg]
  B_l: 50.0          # load damping [N s/m]
  K: 50000.0         # spring stiffness [N/m]
  N: 7.9577472e-4    # screw lead / 2 pi [m/rad]
controller:
  architecture: [none, dobm, dobt]
  feedforward: [zero, proposed]
  gain_convention: normalized
  q_damping: 1.0
  K_p: [0.01, 10]
  K_d: [0.0001, 0.1]
  f_dob_hz: [1, 1000]
  B_imp: 0.0
  K_imp: [0.0, 5.0e6]
safety:
  port: load
  margin: 0.0
objective: rendered_stiffness
