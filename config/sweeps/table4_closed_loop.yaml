# Table 4 of the paper in closed loop: each measurement error alone (both signs), and all of
# them together (all +, all -, and 32 random sign combinations per case), for every controller,
# on the six Table A cases (10 s each: two operating conditions per case).
#
# Table 4 -> perturbation: P_IVC +-0.05 bar and T_IVC +-5 K are biases of the plant's P_IVC and
# T_IVC sensors; EGR +-5 % is a bias of +-0.05 on the EGR estimate the controllers get (read as
# percentage points, as in the calibration's Table 4 study); the equivalence ratios' +-10 % are
# relative errors of the phi_DI / phi_NG signals; X_r +-0.03 is an error of the controllers'
# mean residual fraction x_r_mean (the model input that stands in for the unmeasurable X_r).
#
#   dualfuel sweep config/sweeps/table4_closed_loop.yaml  # -> out/sweeps/table4_closed_loop/
name: table4_closed_loop
description: "Table 4's measurement errors in closed loop, one at a time and all combined, Table A cases 1-6"
cases: [case1, case2, case3, case4, case5, case6]
controllers: all
seed: 4
scenarios: 1
variants:
  - name: nominal
  - name: p_ivc+0.05
    sensors: {p_ivc: {bias: 0.05}}  # bar
  - name: p_ivc-0.05
    sensors: {p_ivc: {bias: -0.05}}  # bar
  - name: t_ivc+5
    sensors: {t_ivc: {bias: 5}}  # K
  - name: t_ivc-5
    sensors: {t_ivc: {bias: -5}}  # K
  - name: egr+0.05
    signals: {egr: {bias: 0.05}}  # EGR-estimate fraction
  - name: egr-0.05
    signals: {egr: {bias: -0.05}}  # EGR-estimate fraction
  - name: phi_di+0.1
    signals: {phi_di: {scale: 0.1}}  # relative
  - name: phi_di-0.1
    signals: {phi_di: {scale: -0.1}}  # relative
  - name: phi_ng+0.1
    signals: {phi_ng: {scale: 0.1}}  # relative
  - name: phi_ng-0.1
    signals: {phi_ng: {scale: -0.1}}  # relative
  - name: x_r+0.03
    model: {x_r_mean: {bias: 0.03}}  # residual fraction
  - name: x_r-0.03
    model: {x_r_mean: {bias: -0.03}}  # residual fraction
  - name: all+
    sensors: {p_ivc: {bias: 0.05}, t_ivc: {bias: 5}}
    signals: {egr: {bias: 0.05}, phi_di: {scale: 0.1}, phi_ng: {scale: 0.1}}
    model: {x_r_mean: {bias: 0.03}}
  - name: all-
    sensors: {p_ivc: {bias: -0.05}, t_ivc: {bias: -5}}
    signals: {egr: {bias: -0.05}, phi_di: {scale: -0.1}, phi_ng: {scale: -0.1}}
    model: {x_r_mean: {bias: -0.03}}
  - name: all_mixed_signs
    scenarios: 32
    sensors: {p_ivc: {bias: {choice: [-0.05, 0.05]}}, t_ivc: {bias: {choice: [-5, 5]}}}
    signals:
      egr: {bias: {choice: [-0.05, 0.05]}}
      phi_di: {scale: {choice: [-0.1, 0.1]}}
      phi_ng: {scale: {choice: [-0.1, 0.1]}}
    model: {x_r_mean: {bias: {choice: [-0.03, 0.03]}}}
