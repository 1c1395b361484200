# Monte Carlo robustness: 1000 ten-second scenarios, each with a random operating point and two
# random transitions inside Table 2 of the paper, plant variability, sensor errors and errors of
# the signals and model the controllers use; every controller runs every scenario.
#
# Table 2 -> case signals: speed 1200-1500 rpm; P_IVC 2.85-4.37 bar abs is the manifold pressure,
# so p_im_gauge 1.837-3.356 bar; T_IVC 372.6-408.9 K is t_im + 75-95 K here (the partly cooled
# EGR, wall heating and hot residual gas of engine.gas_exchange), so t_im 290-333 K (measured at
# the box's corners: T_IVC 373-410 K); phi_DI 0.2-0.5; phi_NG 0.2-0.7; EGR 0-0.5. The reference CA50
# is drawn from 6-10 CAD aTDC (Table A uses 8 and 10).
#
#   dualfuel sweep config/sweeps/monte_carlo.yaml             # -> out/sweeps/monte_carlo/
name: monte_carlo
description: "1000 random operating points and transitions within Table 2, with plant variability and sensor errors"
cases: [case1]
controllers: all
duration: 10.0
seed: 2026
scenarios: 1000
variants:
  - name: random
    operating_point:
      speed: {uniform: [1200, 1500]}
      p_im_gauge: {uniform: [1.837, 3.356]}
      t_im: {uniform: [290, 333]}
      phi_di: {uniform: [0.2, 0.5]}
      phi_ng: {uniform: [0.2, 0.7]}
      egr: {uniform: [0.0, 0.5]}
      ca50_ref: {uniform: [6.0, 10.0]}
    transitions:                 # at 3.33 s and 6.67 s
      count: 2
      ramp: {uniform: [0.0, 1.0]}
      set:
        speed: {uniform: [1200, 1500]}
        p_im_gauge: {uniform: [1.837, 3.356]}
        phi_di: {uniform: [0.2, 0.5]}
        phi_ng: {uniform: [0.2, 0.7]}
        egr: {uniform: [0.0, 0.5]}
        ca50_ref: {uniform: [6.0, 10.0]}
    plant:
      seed: random
      ignition_variability: {uniform: [0.0, 0.05]}
      burn_variability: {uniform: [0.0, 0.05]}
    sensors:
      p_ivc: {bias: {normal: [0.0, 0.025]}, noise: {uniform: [0.0, 0.02]}}     # bar
      t_ivc: {bias: {normal: [0.0, 2.5]}, noise: {uniform: [0.0, 2.0]}}        # K
      o2_intake: {bias: {normal: [0.0, 0.001]}}                                 # mass fraction
      ca50: {noise: {uniform: [0.0, 0.5]}}                                      # CAD
    signals:
      phi_di: {scale: {normal: [0.0, 0.05]}}
      phi_ng: {scale: {normal: [0.0, 0.05]}}
    model:
      x_r_mean: {bias: {uniform: [-0.015, 0.015]}}
