# DOBt with C_ff = 0 at the spring port on the rotary benchmark plant (benchmarks/specs/
# rotary_sea.yaml), K_d = 0.01 and f_dob = 10 Hz fixed: the passive designs have K_p in
# [0.28067, 0.28099] (0.1 % of the K_p box) with K_imp in an interval at most 0.1 % wide
# just below K (exact K_imp intervals, synth.certification.interval: [0.9990 K, K] at the
# box's lower K_p end, one point at K_p = 0.28099).
name: rotary-narrow
plant:
  kind: rotary
  J_m: 2.0e-5
  B_m: 1.0e-4
  J_l: 0.05
  B_l: 0.5
  K: 300.0
  N: 0.01
controller:
  architecture: [dobt]
  feedforward: [zero]
  gain_convention: normalized
  q_damping: 1.0
  K_p: [0.2806737, 3.0]
  K_d: 0.01
  f_dob_hz: 10.0
  B_imp: 0.0
  K_imp: [0.0, 3.0e4]
safety:
  port: spring
  margin: 0.0
objective: k_imp
solver:
  starts: 1          # one start misses the region (no design found, not proven)
