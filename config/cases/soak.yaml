# Soak run: 10 minutes of simulated driving with random ramps of speed, manifold state,
# fuelling, EGR and reference, generated once with numpy seed 2026.
# Run with: dualfuel run config/cases/soak.yaml
name: soak
description: 'Soak: a 10-minute simulated drive with random ramps of every operating-point input (seed 2026)'
duration: 600.0
seed: 0
controllers: [adaptive, feedforward]
shadow: true
initial: {speed: 1200, p_im_gauge: 2.0, t_im: 300, phi_di: 0.4, phi_ng: 0.4, egr: 0.25, ca50_ref: 8.0}
changes:
- at: 5.0
  ramp: 1.43
  set: {phi_ng: 0.342, speed: 1437.0, egr: 0.362}
- at: 9.85
  ramp: 2.8
  set: {t_im: 309.0, speed: 1426.0, phi_di: 0.403}
- at: 21.26
  ramp: 1.19
  set: {phi_di: 0.345, t_im: 306.0}
- at: 27.89
  ramp: 0.53
  set: {phi_ng: 0.379}
- at: 33.34
  ramp: 1.99
  set: {p_im_gauge: 2.061}
- at: 39.73
  ramp: 2.02
  set: {p_im_gauge: 2.007, egr: 0.379, ca50_ref: 8.254}
- at: 47.22
  ramp: 2.24
  set: {speed: 1294.0, egr: 0.105}
- at: 57.06
  ramp: 1.95
  set: {phi_di: 0.338, p_im_gauge: 2.239}
- at: 65.4
  ramp: 1.55
  set: {speed: 1348.0, phi_di: 0.394}
- at: 74.36
  ramp: 2.49
  set: {egr: 0.208, t_im: 300.0, ca50_ref: 8.0}
- at: 79.59
  ramp: 2.97
  set: {ca50_ref: 6.235}
- at: 87.43
  ramp: 1.54
  set: {phi_di: 0.455, t_im: 319.0, phi_ng: 0.555}
- at: 95.94
  ramp: 2.87
  set: {p_im_gauge: 1.814}
- at: 103.19
  ramp: 0.73
  set: {speed: 1204.0, phi_ng: 0.442, p_im_gauge: 2.095}
- at: 110.73
  ramp: 2.8
  set: {phi_di: 0.338, phi_ng: 0.577}
- at: 121.83
  ramp: 1.87
  set: {phi_di: 0.483, speed: 1270.0}
- at: 130.5
  ramp: 1.51
  set: {phi_ng: 0.506, t_im: 292.0, speed: 1382.0}
- at: 140.86
  ramp: 2.14
  set: {ca50_ref: 7.353, phi_di: 0.434}
- at: 146.03
  ramp: 0.71
  set: {t_im: 307.0, p_im_gauge: 1.939}
- at: 152.87
  ramp: 1.3
  set: {egr: 0.125, phi_di: 0.324, ca50_ref: 8.653}
- at: 162.73
  ramp: 1.9
  set: {phi_di: 0.492}
- at: 172.22
  ramp: 1.04
  set: {phi_ng: 0.46, phi_di: 0.443}
- at: 181.99
  ramp: 1.52
  set: {p_im_gauge: 1.861, ca50_ref: 7.412, phi_ng: 0.585}
- at: 187.25
  ramp: 1.42
  set: {speed: 1230.0}
- at: 192.8
  ramp: 1.3
  set: {ca50_ref: 8.344}
- at: 198.01
  ramp: 1.56
  set: {ca50_ref: 6.735, speed: 1427.0, phi_di: 0.411}
- at: 205.08
  ramp: 2.45
  set: {p_im_gauge: 2.019}
- at: 209.87
  ramp: 0.8
  set: {phi_ng: 0.386, egr: 0.083}
- at: 215.36
  ramp: 2.84
  set: {phi_di: 0.315, phi_ng: 0.541}
- at: 221.54
  ramp: 1.24
  set: {egr: 0.287}
- at: 230.53
  ramp: 2.95
  set: {egr: 0.11}
- at: 240.5
  ramp: 2.16
  set: {ca50_ref: 7.286, phi_ng: 0.265}
- at: 249.06
  ramp: 1.94
  set: {phi_di: 0.428}
- at: 256.99
  ramp: 1.22
  set: {phi_ng: 0.342, egr: 0.31}
- at: 265.43
  ramp: 2.36
  set: {p_im_gauge: 2.263}
- at: 275.95
  ramp: 2.74
  set: {t_im: 316.0, speed: 1262.0}
- at: 285.1
  ramp: 1.54
  set: {p_im_gauge: 1.813}
- at: 290.89
  ramp: 1.97
  set: {p_im_gauge: 1.907, t_im: 303.0}
- at: 298.81
  ramp: 1.83
  set: {phi_ng: 0.368}
- at: 305.12
  ramp: 1.88
  set: {phi_di: 0.477, speed: 1205.0}
- at: 310.63
  ramp: 1.42
  set: {ca50_ref: 7.181, phi_ng: 0.472, phi_di: 0.373}
- at: 317.53
  ramp: 2.98
  set: {phi_ng: 0.394, speed: 1241.0}
- at: 322.71
  ramp: 0.69
  set: {phi_di: 0.324}
- at: 327.28
  ramp: 0.78
  set: {speed: 1475.0, egr: 0.249}
- at: 335.98
  ramp: 2.83
  set: {t_im: 319.0}
- at: 345.28
  ramp: 1.76
  set: {ca50_ref: 7.759}
- at: 355.32
  ramp: 1.0
  set: {phi_ng: 0.406}
- at: 358.45
  ramp: 2.84
  set: {speed: 1500.0, phi_di: 0.447, phi_ng: 0.373}
- at: 368.02
  ramp: 0.77
  set: {speed: 1299.0}
- at: 374.08
  ramp: 0.79
  set: {ca50_ref: 8.79, phi_ng: 0.555}
- at: 383.91
  ramp: 2.44
  set: {ca50_ref: 7.669, p_im_gauge: 2.012, phi_di: 0.482}
- at: 391.79
  ramp: 1.74
  set: {egr: 0.045}
- at: 396.55
  ramp: 2.27
  set: {phi_di: 0.448}
- at: 403.51
  ramp: 1.3
  set: {phi_di: 0.413, speed: 1318.0, phi_ng: 0.384}
- at: 407.21
  ramp: 1.78
  set: {p_im_gauge: 2.331, ca50_ref: 9.429}
- at: 412.53
  ramp: 1.81
  set: {t_im: 293.0}
- at: 417.03
  ramp: 1.46
  set: {egr: 0.283, ca50_ref: 8.072}
- at: 426.47
  ramp: 2.73
  set: {egr: 0.327, p_im_gauge: 1.986}
- at: 438.25
  ramp: 2.21
  set: {t_im: 311.0}
- at: 445.68
  ramp: 2.84
  set: {phi_ng: 0.56, egr: 0.363, phi_di: 0.329}
- at: 455.7
  ramp: 1.82
  set: {egr: 0.212}
- at: 461.13
  ramp: 0.87
  set: {speed: 1418.0, phi_ng: 0.231}
- at: 467.3
  ramp: 1.23
  set: {speed: 1340.0, p_im_gauge: 1.972}
- at: 474.66
  ramp: 2.44
  set: {p_im_gauge: 2.27, phi_di: 0.488}
- at: 482.14
  ramp: 2.98
  set: {phi_di: 0.342, egr: 0.15}
- at: 487.87
  ramp: 0.86
  set: {phi_di: 0.478, t_im: 301.0, phi_ng: 0.295}
- at: 495.99
  ramp: 1.81
  set: {speed: 1342.0}
- at: 500.19
  ramp: 1.26
  set: {phi_di: 0.35}
- at: 510.89
  ramp: 2.39
  set: {phi_ng: 0.348, phi_di: 0.42}
- at: 518.32
  ramp: 2.2
  set: {phi_ng: 0.313}
- at: 529.17
  ramp: 1.05
  set: {phi_di: 0.351, phi_ng: 0.358}
- at: 532.49
  ramp: 1.29
  set: {speed: 1416.0, t_im: 292.0}
- at: 541.7
  ramp: 2.22
  set: {ca50_ref: 7.577, t_im: 291.0, p_im_gauge: 2.257}
- at: 550.42
  ramp: 1.63
  set: {phi_di: 0.423, speed: 1441.0, t_im: 299.0}
- at: 555.91
  ramp: 2.83
  set: {egr: 0.352, p_im_gauge: 2.161}
- at: 561.34
  ramp: 2.83
  set: {speed: 1237.0}
- at: 567.33
  ramp: 1.53
  set: {t_im: 311.0, phi_di: 0.394, speed: 1444.0}
- at: 574.83
  ramp: 1.05
  set: {ca50_ref: 8.436, egr: 0.241, p_im_gauge: 2.378}
- at: 578.6
  ramp: 0.82
  set: {egr: 0.358, phi_ng: 0.493, p_im_gauge: 1.934}
- at: 582.18
  ramp: 1.79
  set: {phi_ng: 0.292, t_im: 294.0, phi_di: 0.384}
