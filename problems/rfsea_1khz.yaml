# The paper's RFSEA (problems/rfsea_icra2020.yaml) as it would be deployed: a 1 kHz
# controller with one sample of computation delay, the sampled-data load-port
# condition enforced during synthesis (export.enforce_discrete), and 1 N s/m of
# required passivity margin.  The continuous optimum of the paper problem loses
# load-port passivity at 1 kHz (synth synthesize problems/rfsea_icra2020.yaml warns).
name: rfsea-1khz
plant:
  J_m: 6.4e-6
  B_m: 6.0e-5
  J_l: 7.0
  B_l: 100.0
  K: 141350.0
  N: 1.2732366e-4
controller:
  architecture: [none, dobm, dobt]
  feedforward: [proposed]
  gain_convention: normalized
  q_damping: 1.0
  K_p: [0.1, 10]
  K_d: [0.01, 0.1]
  f_dob_hz: [10, 100]
  B_imp: 0.0
  K_imp: [0.0, 1.0e7]
safety:
  port: load
  margin: 1.0
objective: rendered_stiffness
export:
  sample_rate_hz: 1000.0
  delay_samples: 1
  enforce_discrete: true
