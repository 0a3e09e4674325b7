# A subnormal Q cutoff (5e-324 Hz): the discretised filters would divide by zero.
name: rfsea-fixed
plant:
  J_m: 6.4e-6
  B_m: 6.0e-5
  J_l: 7.0
  B_l: 100.0
  K: 141350.0
  N: 1.2732366e-4
controller:
  architecture: [none, dobm, dobt]
  feedforward: [zero, original, proposed]
  gain_convention: normalized
  q_damping: 1.0
  K_p: 1.0
  K_d: 0.05
  f_dob_hz: 5.0e-324
  B_imp: 0.0
  K_imp: 141350.0
safety:
  port: load
