# A small hardware co-design sweep (docs/sweep.md): 3 springs x 2 gear ratios x 2 motors
# = 12 candidates, 2 structures each (24 syntheses, continuous time), around the paper's
# RFSEA (problems/rfsea_icra2020_continuous.yaml).  The motors are the illustrative
# catalogue problems/motors_example.csv (not real products).
#   synth sweep problems/sweep_example.yaml -o out/sweep.parquet --report out/sweep-report
name: sweep-example
plant:
  J_m: 6.4e-6        # replaced by each motor row
  B_m: 6.0e-5        # replaced by each motor row
  J_l: 7.0           # load inertia [kg]
  B_l: 100.0         # load damping [N s/m]
  K: 141350.0        # replaced by sweep.plant.K
  N: 1.2732366e-4    # replaced by sweep.plant.N
controller:
  architecture: [none, dobm]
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
  margin: 0.0
objective: rendered_stiffness
solver:
  starts: 2          # fewer multi-starts than the default 6, to keep the example short
sweep:
  plant:
    K: [70000.0, 141350.0, 280000.0]      # spring stiffness [N/m]
    N: [1.2732366e-4, 2.5464732e-4]       # inverse gear ratio [m/rad] (1/7854, 1/3927)
  motors: motors_example.csv
