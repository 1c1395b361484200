# The drive cycle (config/cases/drive_cycle.yaml, 600 s) with Table 4's measurement errors, all at
# once with random signs, plus the unperturbed run, for every controller.
#
#   dualfuel sweep config/sweeps/drive_cycle.yaml              # -> out/sweeps/drive_cycle/
name: drive_cycle
description: "The 600-s heavy-duty drive cycle, unperturbed and with Table 4's errors combined (random signs)"
cases: [drive_cycle]
controllers: all
seed: 11
variants:
  - name: nominal
  - name: all_mixed_signs
    scenarios: 7
    sensors: {p_ivc: {bias: {choice: [-0.05, 0.05]}}, t_ivc: {bias: {choice: [-5, 5]}}}
    signals:
      egr: {bias: {choice: [-0.05, 0.05]}}
      phi_di: {scale: {choice: [-0.1, 0.1]}}
      phi_ng: {scale: {choice: [-0.1, 0.1]}}
    model: {x_r_mean: {bias: {choice: [-0.03, 0.03]}}}
