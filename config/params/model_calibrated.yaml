# CA50 model (Eqn 22) calibrated by `dualfuel calibrate`: gradient descent, objective ca50.
# Data: virtual engine, 1054 Latin-hypercube points over Table 2 (SOI -20 to 6 CAD, kept where CA50 is within 2-14 CAD aTDC), seed 0; 211 points held out.
# Held-out errors: CA50 SD 0.3534 CAD, max 0.9973 CAD; SOC SD 1.2525 CAD, max 5.6617 CAD.
# Units: pressure bar, temperature K, speed rpm, fractions 0-1, angles CAD.
# x_r_mean is the mean residual gas fraction of the fitted points.
/**:
  ros__parameters:
    c1: 1.738228e-03
    c2: 4.233116e-04
    c3: 1.529271e+00
    c4: 2.363448e-01
    c5: 2.492879e+03
    c6: -2.896157e-01
    c8: 1.852464e-02
    c9: -3.270920e-01
    c10: -6.744307e-01
    c11: 2.194181e+00
    k_c: 1.104164e+00
    x_r_mean: 4.171756e-02
