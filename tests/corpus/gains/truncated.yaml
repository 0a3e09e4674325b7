# synth gain file (format_version 1); every field is documented in docs/gain-file.md
format_version: 1
kind: synth-gain-file
generator: synth 0.1.0
spec:
  name: rfsea-icra2020
  sha256: c60d56afb56020b15fd8eb1c1de9534777a6945a7fc55a7acb8ffdde1aedbb05
structure:
  architecture: dobm
  feedforward: proposed
  gain_convention: normalized
  key: dobm_proposed
conventions:
  coordinates: spring coordinates; theta_l, omega_l positive into the actuator; Z_s = tau_s / omega_l;
    load port Y = 1/(J_l s + B_l + Z_s)
  impedance_law: 'tau_ref = I omega_l, I = K_imp/s + B_imp (runtime: tau_ref = K_imp theta_l + B_imp omega_l)'
  torque_law: u = C (tau_ref - tau_s) + C_ff tau_ref - dhat, C = g (K_p + K_d s)
  dob: dhat = Q Pm^-1 omega_m - Q u = F omega_m - Q u
  polynomial_order: ascending powers of s (index k multiplies s^k)
  sos: y[k] = b0 u[k] + b1 u[k-1] + b2 u[k-2] - a1 y[k-1] - a2 y[k-2]
  units:
    K_imp: N/m
    B_imp: N s/m
    K_p: '1'
    K_d: s
    f_dob_hz: Hz
    q_damping: '1'
    J_m: kg m^2
    B_m: N m s/rad
    J_l: kg
    B_l: N s/m
    K: N/m
    N: m/rad
    tau_s: N
    omega_m: rad/s
    theta_l: m
    omega_l: m/s
    u: N m
    margin: N s/m
    worst_omega: rad/s
gains:
  K_imp: 146545.87891216058
  B_imp: 0.0
  K_p: 1.8758469321782418
  K_d: 0.1
  f_dob_hz: 10.000000009671634
  q_damping: 1.0
  g: 0.00012732366
plant:
  J_m: 6.4e-06
  B_m: 6.0e-05
  J_l: 7.0
  B_l: 100.0
  K: 141350.0
  N: 0.00012732366
  nominal:
    J_m: 6.4e-06
    B_m: 6.0e-05
rendered_stiffness_N_per_m: 146545.87891216058
rendered_ratio: 1.0367589594068665
continuous:
  blocks:
    I:
      num: [146545.87891216058, 0.0]
      den: [0.0, 1.0]
    C:
      num: [0.00023883969700470555, 1.27