# CA50 model (Eqn 22) calibrated by `dualfuel calibrate`: gradient descent, objective soc+ca50.
# Data: virtual engine, 1054 Latin-hypercube points over Table 2, seed 0; 211 points held out.
# Held-out errors: CA50 SD 0.5731 CAD, max 1.8196 CAD; SOC SD 0.2203 CAD, max 0.6180 CAD.
# Units: pressure bar, temperature K, speed rpm, fractions 0-1, angles CAD.
# x_r_mean is the mean residual gas fraction of the fitted points.
/**:
  ros__parameters:
    c1: 2.527731e-04
    c2: 3.248626e-04
    c3: 1.696165e+00
    c4: -5.737010e-02
    c5: 9.158291e+03
    c6: -5.316313e-01
    c8: 1.075964e+00
    c9: 1.629597e-01
    c10: -3.843543e-01
    c11: 3.227914e+00
    k_c: 1.189231e+00
    x_r_mean: 3.413821e-02
