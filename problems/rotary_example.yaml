# A rotary SEA, ILLUSTRATIVE values (plausible for a small 50:1 geared joint; not a
# measured actuator).  synth works in spring coordinates (docs/spec.md): for a rotary SEA
# the "spring deflection" is an angle, so every linear unit has its rotary counterpart:
# K [N m/rad], J_l [kg m^2], B_l [N m s/rad], K_imp [N m/rad], B_imp [N m s/rad],
# forces [N m]; N is the spring angle per motor angle [rad/rad] = 1 / gear ratio.
# `kind: rotary` makes every table, plot, report and export print these units.
name: rotary-example
plant:
  kind: rotary
  J_m: 1.0e-5        # rotor + gearbox inertia, motor side [kg m^2] (reflected: J_m / N^2 = 0.025)
  B_m: 2.0e-5        # motor viscous damping [N m s/rad]
  J_l: 0.05          # load (link) inertia [kg m^2]
  B_l: 0.5           # load damping [N m s/rad]
  K: 300.0           # torsional spring stiffness [N m/rad]
  N: 0.02            # 1 / gear ratio (50:1) [rad/rad]
controller:
  architecture: [dobt]
  feedforward: [proposed]
  gain_convention: normalized
  q_damping: 1.0
  K_p: 1.0
  K_d: 0.01
  f_dob_hz: 20.0
  B_imp: 0.0
  K_imp: 150.0       # [N m/rad]: K/2, proved passive at the load port at 1 kHz/1 (K_imp = K is not proved there)
safety:
  port: load
export:
  sample_rate_hz: 1000.0
  delay_samples: 1
