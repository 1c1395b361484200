# Heavy-duty transient drive cycle: 600 s in the four segments of the US EPA heavy-duty
# FTP transient engine cycle (NYNF, LANF, LAFY, NYNF; 40 CFR 86 Appendix I (f)), each
# compressed to 150 s, normalised speed/load mapped to this engine (see
# dualfuel_ros/sim/drive_cycle.py). Generated, do not edit:
#   python -m dualfuel_ros.sim.drive_cycle > config/cases/drive_cycle.yaml
# Run: dualfuel run config/cases/drive_cycle.yaml
name: drive_cycle
description: 'Heavy-duty transient drive cycle, 600 s: the four segments of the US FTP heavy-duty transient
  cycle (NYNF, LANF, LAFY, NYNF), 150 s each'
duration: 600.0
seed: 0
controllers: [adaptive, feedforward]
shadow: true
initial: {speed: 800.0, p_im_gauge: 0.354, t_im: 305.5, phi_di: 0.154, phi_ng: 0.062, egr: 0.345, ca50_ref: 8.04}
changes:
- at: 7.87
  ramp: 2.03
  set: {speed: 1081.9, p_im_gauge: 0.669, t_im: 308.4, phi_di: 0.1773, phi_ng: 0.132, egr: 0.3159, ca50_ref: 8.273}
- at: 12.28
  ramp: 2.48
  set: {speed: 1182.4, p_im_gauge: 0.452, t_im: 306.4, phi_di: 0.1612, phi_ng: 0.0837, egr: 0.336, ca50_ref: 8.112}
- at: 16.57
  ramp: 2.16
  set: {speed: 1057.2, p_im_gauge: 0.46, t_im: 306.5, phi_di: 0.1619, phi_ng: 0.0856, egr: 0.3352, ca50_ref: 8.119}
- at: 22.99
  ramp: 2.99
  set: {speed: 862.4, p_im_gauge: 1.296, t_im: 314.2, phi_di: 0.2238, phi_ng: 0.2714, egr: 0.2578, ca50_ref: 8.738}
- at: 29.45
  ramp: 2.78
  set: {speed: 800.0, p_im_gauge: 0.375, t_im: 305.7, phi_di: 0.1556, phi_ng: 0.0667, egr: 0.3431, ca50_ref: 8.056}
- at: 35.75
  ramp: 1.05
  set: {speed: 1245.1, p_im_gauge: 1.076, t_im: 312.2, phi_di: 0.2075, phi_ng: 0.2225, egr: 0.2781, ca50_ref: 8.575}
- at: 39.14
  ramp: 2.66
  set: {speed: 1071.7, p_im_gauge: 1.23, t_im: 313.6, phi_di: 0.2189, phi_ng: 0.2567, egr: 0.2639, ca50_ref: 8.689}
- at: 42.5
  ramp: 2.96
  set: {speed: 800.0, p_im_gauge: 0.308, t_im: 305.1, phi_di: 0.1506, phi_ng: 0.0518, egr: 0.3492, ca50_ref: 8.006}
- at: 49.49
  ramp: 2.54
  set: {speed: 880.1, p_im_gauge: 2.347, t_im: 324.0, phi_di: 0.3016, phi_ng: 0.5048, egr: 0.1605, ca50_ref: 9.516}
- at: 53.71
  ramp: 2.22
  set: {speed: 800.0, p_im_gauge: 0.33, t_im: 305.3, phi_di: 0.1522, phi_ng: 0.0566, egr: 0.3472, ca50_ref: 8.022}
- at: 56.77
  ramp: 2.15
  set: {speed: 1095.4, p_im_gauge: 1.57, t_im: 316.8, phi_di: 0.2441, phi_ng: 0.3322, egr: 0.2324, ca50_ref: 8.941}
- at: 63.28
  ramp: 2.88
  set: {speed: 800.0, p_im_gauge: 0.404, t_im: 306.0, phi_di: 0.1577, phi_ng: 0.0731, egr: 0.3404, ca50_ref: 8.077}
- at: 67.45
  ramp: 2.78
  set: {speed: 938.7, p_im_gauge: 1.132, t_im: 312.7, phi_di: 0.2116, phi_ng: 0.2348, egr: 0.273, ca50_ref: 8.616}
- at: 75.24
  ramp: 2.67
  set: {speed: 800.0, p_im_gauge: 0.434, t_im: 306.2, phi_di: 0.1599, phi_ng: 0.0798, egr: 0.3376, ca50_ref: 8.099}
- at: 79.72
  ramp: 2.24
  set: {speed: 800.0, p_im_gauge: 0.378, t_im: 305.7, phi_di: 0.1557, phi_ng: 0.0672, egr: 0.3428, ca50_ref: 8.057}
- at: 86.49
  ramp: 2.12
  set: {speed: 1133.0, p_im_gauge: 0.589, t_im: 307.7, phi_di: 0.1714, phi_ng: 0.1142, egr: 0.3232, ca50_ref: 8.214}
- at: 90.27
  ramp: 2.53
  set: {speed: 800.0, p_im_gauge: 0.331, t_im: 305.3, phi_di: 0.1523, phi_ng: 0.0569, egr: 0.3471, ca50_ref: 8.023}
- at: 93.3
  ramp: 1.62
  set: {speed: 800.0, p_im_gauge: 0.319, t_im: 305.2, phi_di: 0.1514, phi_ng: 0.0542, egr: 0.3482, ca50_ref: 8.014}
- at: 101.23
  ramp: 1.85
  set: {speed: 800.0, p_im_gauge: 0.385, t_im: 305.8, phi_di: 0.1563, phi_ng: 0.0688, egr: 0.3422, ca50_ref: 8.063}
- at: 106.88
  ramp: 2.66
  set: {speed: 999.8, p_im_gauge: 0.901, t_im: 310.6, phi_di: 0.1945, phi_ng: 0.1835, egr: 0.2944, ca50_ref: 8.445}
- at: 110.46
  ramp: 1.14
  set: {speed: 800.0, p_im_gauge: 0.312, t_im: 305.1, phi_di: 0.1509, phi_ng: 0.0526, egr: 0.3489, ca50_ref: 8.009}
- at: 116.37
  ramp: 2.19
  set: {speed: 1181.4, p_im_gauge: 1.86, t_im: 319.4, phi_di: 0.2655, phi_ng: 0.3966, egr: 0.2056, ca50_ref: 9.155}
- at: 122.71
  ramp: 2.79
  set: {speed: 800.0, p_im_gauge: 0.31, t_im: 305.1, phi_di: 0.1507, phi_ng: 0.0521, egr: 0.3491, ca50_ref: 8.007}
- at: 128.9
  ramp: 1.43
  set: {speed: 1093.6, p_im_gauge: 1.078, t_im: 312.2, phi_di: 0.2076, phi_ng: 0.2228, egr: 0.278, ca50_ref: 8.576}
- at: 135.15
  ramp: 1.58
  set: {speed: 1045.6, p_im_gauge: 1.127, t_im: 312.7, phi_di: 0.2113, phi_ng: 0.2338, egr: 0.2734, ca50_ref: 8.613}
- at: 138.21
  ramp: 2.89
  set: {speed: 926.1, p_im_gauge: 1.838, t_im: 319.2, phi_di: 0.2639, phi_ng: 0.3917, egr: 0.2076, ca50_ref: 9.139}
- at: 143.67
  ramp: 2.51
  set: {speed: 800.0, p_im_gauge: 0.404, t_im: 306.0, phi_di: 0.1577, phi_ng: 0.0732, egr: 0.3403, ca50_ref: 8.077}
- at: 150.0
  ramp: 1.05
  set: {speed: 1381.4, p_im_gauge: 1.881, t_im: 319.6, phi_di: 0.2671, phi_ng: 0.4012, egr: 0.2037, ca50_ref: 9.171}
- at: 157.78
  ramp: 1.71
  set: {speed: 800.0, p_im_gauge: 0.365, t_im: 305.6, phi_di: 0.1548, phi_ng: 0.0644, egr: 0.344, ca50_ref: 8.048}
- at: 164.32
  ramp: 2.02
  set: {speed: 1158.2, p_im_gauge: 1.997, t_im: 320.7, phi_di: 0.2757, phi_ng: 0.4272, egr: 0.1928, ca50_ref: 9.257}
- at: 171.21
  ramp: 2.37
  set: {speed: 1057.3, p_im_gauge: 1.664, t_im: 317.6, phi_di: 0.251, phi_ng: 0.353, egr: 0.2237, ca50_ref: 9.01}
- at: 175.37
  ramp: 2.32
  set: {speed: 800.0, p_im_gauge: 0.418, t_im: 306.1, phi_di: 0.1587, phi_ng: 0.0762, egr: 0.3391, ca50_ref: 8.087}
- at: 181.21
  ramp: 1.24
  set: {speed: 1499.0, p_im_gauge: 2.182, t_im: 322.4, phi_di: 0.2894, phi_ng: 0.4682, egr: 0.1757, ca50_ref: 9.394}
- at: 188.79
  ramp: 2.32
  set: {speed: 1138.6, p_im_gauge: 1.545, t_im: 316.5, phi_di: 0.2422, phi_ng: 0.3267, egr: 0.2347, ca50_ref: 8.922}
- at: 197.48
  ramp: 2.99
  set: {speed: 1376.7, p_im_gauge: 1.732, t_im: 318.3, phi_di: 0.2561, phi_ng: 0.3683, egr: 0.2174, ca50_ref: 9.061}
- at: 203.4
  ramp: 1.09
  set: {speed: 1010.6, p_im_gauge: 1.042, t_im: 311.9, phi_di: 0.2049, phi_ng: 0.2148, egr: 0.2813, ca50_ref: 8.549}
- at: 210.44
  ramp: 1.66
  set: {speed: 1038.4, p_im_gauge: 2.397, t_im: 324.4, phi_di: 0.3054, phi_ng: 0.5161, egr: 0.1558, ca50_ref: 9.554}
- at: 217.98
  ramp: 1.74
  set: {speed: 800.0, p_im_gauge: 0.383, t_im: 305.8, phi_di: 0.1562, phi_ng: 0.0685, egr: 0.3423, ca50_ref: 8.062}
- at: 226.15
  ramp: 1.44
  set: {speed: 1016.2, p_im_gauge: 1.074, t_im: 312.2, phi_di: 0.2073, phi_ng: 0.222, egr: 0.2783, ca50_ref: 8.573}
- at: 231.94
  ramp: 1.68
  set: {speed: 1347.7, p_im_gauge: 1.93, t_im: 320.1, phi_di: 0.2707, phi_ng: 0.4121, egr: 0.1991, ca50_ref: 9.207}
- at: 237.01
  ramp: 1.14
  set: {speed: 1080.3, p_im_gauge: 1.784, t_im: 318.7, phi_di: 0.26, phi_ng: 0.3799, egr: 0.2126, ca50_ref: 9.1}
- at: 241.44
  ramp: 2.11
  set: {speed: 1372.3, p_im_gauge: 2.449, t_im: 324.9, phi_di: 0.3092, phi_ng: 0.5276, egr: 0.151, ca50_ref: 9.592}
- at: 247.2
  ramp: 2.9
  set: {speed: 1367.4, p_im_gauge: 1.452, t_im: 315.7, phi_di: 0.2353, phi_ng: 0.306, egr: 0.2433, ca50_ref: 8.853}
- at: 254.31
  ramp: 1.9
  set: {speed: 800.0, p_im_gauge: 0.376, t_im: 305.7, phi_di: 0.1556, phi_ng: 0.0669, egr: 0.343, ca50_ref: 8.056}
- at: 258.85
  ramp: 2.21
  set: {speed: 1405.6, p_im_gauge: 2.444, t_im: 324.9, phi_di: 0.3088, phi_ng: 0.5265, egr: 0.1515, ca50_ref: 9.588}
- at: 264.79
  ramp: 2.19
  set: {speed: 1271.7, p_im_gauge: 2.311, t_im: 323.6, phi_di: 0.299, phi_ng: 0.497, egr: 0.1638, ca50_ref: 9.49}
- at: 270.69
  ramp: 1.31
  set: {speed: 1371.5, p_im_gauge: 0.948, t_im: 311.0, phi_di: 0.198, phi_ng: 0.1941, egr: 0.29, ca50_ref: 8.48}
- at: 276.92
  ramp: 2.54
  set: {speed: 1435.4, p_im_gauge: 2.249, t_im: 323.0, phi_di: 0.2944, phi_ng: 0.4831, egr: 0.1695, ca50_ref: 9.444}
- at: 286.54
  ramp: 2.94
  set: {speed: 1211.2, p_im_gauge: 1.229, t_im: 313.6, phi_di: 0.2188, phi_ng: 0.2564, egr: 0.264, ca50_ref: 8.688}
- at: 292.26
  ramp: 2.77
  set: {speed: 1213.3, p_im_gauge: 1.654, t_im: 317.5, phi_di: 0.2503, phi_ng: 0.3509, egr: 0.2246, ca50_ref: 9.003}
- at: 300.0
  ramp: 2.68
  set: {speed: 1632.3, p_im_gauge: 1.202, t_im: 313.4, phi_di: 0.2168, phi_ng: 0.2505, egr: 0.2665, ca50_ref: 8.668}
- at: 309.12
  ramp: 2.46
  set: {speed: 1392.3, p_im_gauge: 2.829, t_im: 328.4, phi_di: 0.3373, phi_ng: 0.612, egr: 0.1158, ca50_ref: 9.873}
- at: 323.16
  ramp: 2.05
  set: {speed: 1747.2, p_im_gauge: 1.482, t_im: 315.9, phi_di: 0.2375, phi_ng: 0.3126, egr: 0.2406, ca50_ref: 8.875}
- at: 338.62
  ramp: 1.76
  set: {speed: 1665.0, p_im_gauge: 2.505, t_im: 325.4, phi_di: 0.3133, phi_ng: 0.54, egr: 0.1458, ca50_ref: 9.633}
- at: 356.23
  ramp: 1.06
  set: {speed: 1477.2, p_im_gauge: 1.73, t_im: 318.2, phi_di: 0.2559, phi_ng: 0.3678, egr: 0.2176, ca50_ref: 9.059}
- at: 371.76
  ramp: 2.51
  set: {speed: 1452.0, p_im_gauge: 1.677, t_im: 317.7, phi_di: 0.252, phi_ng: 0.3559, egr: 0.2225, ca50_ref: 9.02}
- at: 384.4
  ramp: 1.11
  set: {speed: 1428.9, p_im_gauge: 2.507, t_im: 325.4, phi_di: 0.3135, phi_ng: 0.5404, egr: 0.1457, ca50_ref: 9.635}
- at: 401.05
  ramp: 1.87
  set: {speed: 1595.2, p_im_gauge: 1.683, t_im: 317.8, phi_di: 0.2524, phi_ng: 0.3573, egr: 0.222, ca50_ref: 9.024}
- at: 416.16
  ramp: 2.52
  set: {speed: 1616.5, p_im_gauge: 1.205, t_im: 313.4, phi_di: 0.2171, phi_ng: 0.2512, egr: 0.2662, ca50_ref: 8.671}
- at: 432.26
  ramp: 1.78
  set: {speed: 1696.0, p_im_gauge: 1.637, t_im: 317.4, phi_di: 0.2491, phi_ng: 0.3472, egr: 0.2262, ca50_ref: 8.991}
- at: 450.0
  ramp: 2.88
  set: {speed: 936.5, p_im_gauge: 1.807, t_im: 319.0, phi_di: 0.2616, phi_ng: 0.3848, egr: 0.2105, ca50_ref: 9.116}
- at: 456.81
  ramp: 2.71
  set: {speed: 800.0, p_im_gauge: 0.356, t_im: 305.5, phi_di: 0.1541, phi_ng: 0.0624, egr: 0.3448, ca50_ref: 8.041}
- at: 462.39
  ramp: 1.58
  set: {speed: 800.0, p_im_gauge: 0.419, t_im: 306.1, phi_di: 0.1588, phi_ng: 0.0764, egr: 0.339, ca50_ref: 8.088}
- at: 466.64
  ramp: 1.12
  set: {speed: 1055.4, p_im_gauge: 1.831, t_im: 319.2, phi_di: 0.2634, phi_ng: 0.3901, egr: 0.2083, ca50_ref: 9.134}
- at: 470.31
  ramp: 1.18
  set: {speed: 1156.8, p_im_gauge: 2.396, t_im: 324.4, phi_di: 0.3052, phi_ng: 0.5157, egr: 0.156, ca50_ref: 9.552}
- at: 473.98
  ramp: 1.5
  set: {speed: 800.0, p_im_gauge: 0.423, t_im: 306.1, phi_di: 0.1591, phi_ng: 0.0773, egr: 0.3386, ca50_ref: 8.091}
- at: 480.26
  ramp: 2.52
  set: {speed: 980.4, p_im_gauge: 1.671, t_im: 317.7, phi_di: 0.2515, phi_ng: 0.3546, egr: 0.2231, ca50_ref: 9.015}
- at: 484.81
  ramp: 1.07
  set: {speed: 1227.4, p_im_gauge: 1.6, t_im: 317.0, phi_di: 0.2463, phi_ng: 0.3388, egr: 0.2297, ca50_ref: 8.963}
- at: 489.03
  ramp: 1.92
  set: {speed: 800.0, p_im_gauge: 0.432, t_im: 306.2, phi_di: 0.1598, phi_ng: 0.0794, egr: 0.3378, ca50_ref: 8.098}
- at: 493.44
  ramp: 2.82
  set: {speed: 892.4, p_im_gauge: 0.824, t_im: 309.8, phi_di: 0.1888, phi_ng: 0.1664, egr: 0.3015, ca50_ref: 8.388}
- at: 500.16
  ramp: 1.0
  set: {speed: 1011.8, p_im_gauge: 2.453, t_im: 324.9, phi_di: 0.3095, phi_ng: 0.5286, egr: 0.1506, ca50_ref: 9.595}
- at: 503.38
  ramp: 2.03
  set: {speed: 1127.8, p_im_gauge: 2.596, t_im: 326.3, phi_di: 0.3201, phi_ng: 0.5603, egr: 0.1374, ca50_ref: 9.701}
- at: 506.68
  ramp: 2.88
  set: {speed: 800.0, p_im_gauge: 0.368, t_im: 305.6, phi_di: 0.155, phi_ng: 0.065, egr: 0.3437, ca50_ref: 8.05}
- at: 511.9
  ramp: 1.95
  set: {speed: 800.0, p_im_gauge: 0.397, t_im: 305.9, phi_di: 0.1572, phi_ng: 0.0715, egr: 0.3411, ca50_ref: 8.072}
- at: 519.46
  ramp: 1.0
  set: {speed: 800.0, p_im_gauge: 0.367, t_im: 305.6, phi_di: 0.1549, phi_ng: 0.0648, egr: 0.3438, ca50_ref: 8.049}
- at: 523.77
  ramp: 1.23
  set: {speed: 800.0, p_im_gauge: 0.315, t_im: 305.1, phi_di: 0.1511, phi_ng: 0.0533, egr: 0.3486, ca50_ref: 8.011}
- at: 527.99
  ramp: 2.69
  set: {speed: 924.4, p_im_gauge: 2.253, t_im: 323.1, phi_di: 0.2947, phi_ng: 0.4841, egr: 0.1691, ca50_ref: 9.447}
- at: 532.23
  ramp: 1.01
  set: {speed: 1150.1, p_im_gauge: 2.172, t_im: 322.3, phi_di: 0.2886, phi_ng: 0.4659, egr: 0.1767, ca50_ref: 9.386}
- at: 539.75
  ramp: 2.93
  set: {speed: 800.0, p_im_gauge: 0.374, t_im: 305.7, phi_di: 0.1555, phi_ng: 0.0665, egr: 0.3431, ca50_ref: 8.055}
- at: 543.87
  ramp: 2.49
  set: {speed: 800.0, p_im_gauge: 0.407, t_im: 306.0, phi_di: 0.158, phi_ng: 0.0739, egr: 0.34, ca50_ref: 8.08}
- at: 547.93
  ramp: 2.95
  set: {speed: 800.0, p_im_gauge: 0.314, t_im: 305.1, phi_di: 0.1511, phi_ng: 0.0532, egr: 0.3487, ca50_ref: 8.011}
- at: 554.04
  ramp: 1.08
  set: {speed: 1047.2, p_im_gauge: 1.723, t_im: 318.2, phi_di: 0.2554, phi_ng: 0.3662, egr: 0.2182, ca50_ref: 9.054}
- at: 561.92
  ramp: 1.67
  set: {speed: 990.8, p_im_gauge: 1.289, t_im: 314.2, phi_di: 0.2233, phi_ng: 0.2699, egr: 0.2584, ca50_ref: 8.733}
- at: 568.38
  ramp: 2.72
  set: {speed: 1127.0, p_im_gauge: 1.348, t_im: 314.7, phi_di: 0.2276, phi_ng: 0.2828, egr: 0.253, ca50_ref: 8.776}
- at: 572.31
  ramp: 1.86
  set: {speed: 800.0, p_im_gauge: 0.385, t_im: 305.8, phi_di: 0.1563, phi_ng: 0.0689, egr: 0.3421, ca50_ref: 8.063}
- at: 579.05
  ramp: 2.99
  set: {speed: 984.8, p_im_gauge: 1.853, t_im: 319.4, phi_di: 0.2651, phi_ng: 0.3952, egr: 0.2062, ca50_ref: 9.151}
- at: 586.05
  ramp: 2.92
  set: {speed: 1026.7, p_im_gauge: 1.371, t_im: 314.9, phi_di: 0.2293, phi_ng: 0.288, egr: 0.2508, ca50_ref: 8.793}
- at: 590.97
  ramp: 2.04
  set: {speed: 800.0, p_im_gauge: 0.336, t_im: 305.3, phi_di: 0.1527, phi_ng: 0.0581, egr: 0.3466, ca50_ref: 8.027}
