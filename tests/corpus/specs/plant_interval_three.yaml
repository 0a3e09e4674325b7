# A fixed-gain copy of the paper spec (problems/rfsea_icra2020.yaml) for `synth check`:
# K_p = 1, K_d = 0.05 s, f_dob = 50 Hz, K_imp = K (141350 N/m), B_imp = 0.
name: rfsea-fixed
plant:
  J_m: 6.4e-6
  B_m: 6.0e-5
  J_l: 7.0
  B_l: [50.0, 100.0, 200.0]
  K: 141350.0
  N: 1.2732366e-4
controller:
  architecture: [none, dobm, dobt]
  feedforward: [zero, original, proposed]
  gain_convention: normalized
  q_damping: 1.0
  K_p: 1.0
  K_d: 0.05
  f_dob_hz: 50.0
  B_imp: 0.0
  K_imp: 141350.0
safety:
  port: load
