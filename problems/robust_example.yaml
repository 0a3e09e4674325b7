name: robust-example
plant:
  J_m: 6.4e-6
  B_m: [3.0e-5, 9.0e-5]
  J_l: [3.5, 14.0]
  B_l: [50.0, 200.0]
  K: [113080.0, 169620.0]
  N: 1.2732366e-4
  nominal:
    J_m: [4.48e-6, 8.32e-6]
controller:
  architecture: [none, dobm, dobt]
  feedforward: [zero, proposed]
  K_p: [0.1, 10]
  K_d: [0.01, 0.1]
  f_dob_hz: [10, 100]
  B_imp: 0.0
  K_imp: [0.0, 1.0e7]
