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
      num: [0.00023883969700470555, 1.2732366e-05]
      den: [1.0]
    C_ff:
      num: [0.0, 0.015999963010841164, 0.00012732366]
      den: [3947.8417680721595, 125.66370626512906, 1.0]
    Q:
      num: [3947.8417680721595]
      den: [3947.8417680721595, 125.66370626512906, 1.0]
    P_inv:
      num: [6.0e-05, 6.4e-06]
      den: [1.0]
    F:
      num: [0.23687050608432958, 0.02526618731566182]
      den: [3947.8417680721595, 125.66370626512906, 1.0]
discrete:
  sample_rate_hz: 1000.0
  delay_samples: 1
  method: 'tustin pre-warped at the Q cutoff; C: plain Tustin of g (K_p + K_d s/(1 + s/w_d))'
  prewarp_hz: 10.000000009671634
  derivative_rolloff_hz: 10000.0
  sections:
    C:
      b0: 0.024918009329327206
      b1: -0.02445506588289222
      b2: 0.0
      a1: 0.9383019332245474
      a2: 0.0
    C_ff:
      b0: 0.00012720545977401888
      b1: -0.00023936615085631073
      b2: 0.00011216069108229187
      a1: -1.8781250115206278
      a2: 0.8818383897248396
    Q:
      b0: 0.0009283445510529426
      b1: 0.0018566891021058853
      b2: 0.0009283445510529426
      a1: -1.8781250115206278
      a2: 0.8818383897248396
    F:
      b0: 1.1934601381409097e-05
      b1: 1.1140134612635311e-07
      b2: -1.1823200035282745e-05
      a1: -1.8781250115206278
      a2: 0.8818383897248396
certificates:
  continuous:
    spring:
      port: spring
      passive: false
      margin: -99.99999999997202
      worst_omega: 23.661048267276232
      required_margin: 0.0
      stable: true
      residue_ok: true
      properness_ok: true
      real_part_ok: false
      method: 'exact-rational: Routh(Delta) + residue at 0 + nonnegativity of Re numerator in w^2 (square-free factors, exactly isolated real roots)'
      tolerances: verdict exact on the rational values of the inputs; margin to rel. 1e-12
      reason: real part below required margin (-100 < 0 N s/m)
    load:
      port: load
      passive: true
      margin: 2.7983893896605915e-11
      worst_omega: 23.661048267276232
      required_margin: 0.0
      stable: true
      residue_ok: true
      properness_ok: true
      real_part_ok: true
      method: 'exact-rational: Routh(Delta) + residue at 0 + nonnegativity of Re numerator in w^2 (square-free factors, exactly isolated real roots)'
      tolerances: verdict exact on the rational values of the inputs; margin to rel. 1e-12
      reason: ''
  discrete:
    spring:
      port: spring
      passive: false
      margin: -138.0307350099738
      worst_omega: 21.524608086098006
      required_margin: 0.0
      stable: true
      max_pole_modulus: 0.5
      sample_rate_hz: 1000.0
      delay_samples: 1
      nyquist_omega: 3141.592653589793
      grid_points: 4000
      continuous_passive: false
      lost_passivity: false
      method: 'sampled-data steady state for a sinusoidal load velocity: discrete controller at exp(jwT),
        ZOH and computation delay, exact ZOH-discretised plant (all aliases), fundamental of tau_s; Re
        Z_s on 4000 log-spaced points up to Nyquist, each local minimum refined by bounded Brent; stability
        from the eigenvalues of the sampled closed loop (numeric, floating point)'
      reason: sampled-data real part below required margin (-138.031 < 0 N s/m at 21.52 rad/s)
    load:
      port: load
      passive: false
      margin: -38.030735009973796
      worst_omega: 21.524608086098006
      required_margin: 0.0
      stable: true
      max_pole_modulus: 0.9859489960335169
      sample_rate_hz: 1000.0
      delay_samples: 1
      nyquist_omega: 3141.592653589793
      grid_points: 4000
      continuous_passive: true
      lost_passivity: true
      method: 'sampled-data steady state for a sinusoidal load velocity: discrete controller at exp(jwT),
        ZOH and computation delay, exact ZOH-discretised plant (all aliases), fundamental of tau_s; Re
        Z_s on 4000 log-spaced points up to Nyquist, each local minimum refined by bounded Brent; stability
        from the eigenvalues of the sampled closed loop (numeric, floating point)'
      reason: sampled-data real part below required margin (-38.0307 < 0 N s/m at 21.52 rad/s)
  discrete_warning: 'dobm/proposed load port: passive in continuous time but NOT at 1000 Hz with 1 sample(s)
    delay: sampled-data real part below required margin (-38.0307 < 0 N s/m at 21.52 rad/s)'
