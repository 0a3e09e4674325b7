# The RFSEA of Haninger, Asignacion & Oh (ICRA 2020), Table sys_params, in spring
# coordinates (SI).  The paper lists J_l in kg m^2, B_l in N m s/rad and N in rad/m; in
# the two-mass model in spring coordinates that K [N/m] implies they are kg, N s/m and
# m/rad (docs/model.md, "Units of the parameter table").  Box of the paper's Table
# stiff_results: K_p in [0.1, 10], K_d in [0.01, 0.1], f_dob in [10, 100] Hz, B_imp = 0.
name: rfsea-icra2020
plant:
  J_m: 6.4e-6        # motor inertia [kg m^2]
  B_m: 6.0e-5        # motor damping [N m s/rad]
  J_l: 7.0           # load inertia [kg]
  B_l: 100.0         # load damping [N s/m]
  K: 141350.0        # spring stiffness [N/m]
  N: 1.2732366e-4    # inverse gear ratio, 1/7854 [m/rad]
controller:
  architecture: [none, dobm, dobt]
  feedforward: [zero, original, proposed]
  gain_convention: normalized   # C = N (K_p + K_d s)
  q_damping: 1.0
  K_p: [0.1, 10]
  K_d: [0.01, 0.1]
  f_dob_hz: [10, 100]
  B_imp: 0.0
  K_imp: [0.0, 1.0e7]
safety:
  port: load
  margin: 0.0
objective: rendered_stiffness
