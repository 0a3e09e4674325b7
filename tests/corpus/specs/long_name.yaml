controller:
  B_imp: 0.0
  K_d: 0.05
  K_imp: 141350.0
  K_p: 1.0
  architecture:
  - none
  - dobm
  - dobt
  f_dob_hz: 50.0
  feedforward:
  - zero
  - original
  - proposed
  gain_convention: normalized
  q_damping: 1.0
name: xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx
plant:
  B_l: 100.0
  B_m: 6.0e-05
  J_l: 7.0
  J_m: 6.4e-06
  K: 141350.0
  N: 0.00012732366
safety:
  port: load
