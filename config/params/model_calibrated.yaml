# CA50 model (Eqn 22) calibrated by `dualfuel calibrate`: gradient descent, objective soc+ca50.
# Data: virtual engine, 1054 Latin-hypercube points over Table 2, seed 0; 211 points held out.
# Held-out errors: CA50 SD 0.5732 CAD, max 1.8200 CAD; SOC SD 0.2203 CAD, max 0.6181 CAD.
# Units: pressure bar, temperature K, speed rpm, fractions 0-1, angles CAD.
# x_r_mean is the mean residual gas fraction of the fitted points.
/**:
  ros__parameters:
    c1: 2.528046e-04
    c2: 3.249030e-04
    c3: 1.696144e+00
    c4: -5.738455e-02
    c5: 9.156944e+03
    c6: -5.316459e-01
    c8: 1.075930e+00
    c9: 1.630657e-01
    c10: -3.843454e-01
    c11: 3.227915e+00
    k_c: 1.189185e+00
    x_r_mean: 3.412911e-02
