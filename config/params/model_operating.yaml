# CA50 model (Eqn 22) calibrated by `dualfuel calibrate`: Levenberg-Marquardt, objective ca50.
# Data: virtual engine, 1054 Latin-hypercube points over the operating box, seed 0; 211 points held out.
# Held-out errors: CA50 SD 0.2964 CAD, max 1.2784 CAD; SOC SD 2.0786 CAD, max 9.6720 CAD.
# Units: pressure bar, temperature K, speed rpm, fractions 0-1, angles CAD.
# x_r_mean is the mean residual gas fraction of the fitted points.
/**:
  ros__parameters:
    c1: 5.631261e-03
    c2: 1.477092e-03
    c3: 1.226338e+00
    c4: 2.878818e-02
    c5: 3.402274e+03
    c6: -5.589718e-01
    c8: -1.319424e+00
    c9: -6.598342e-01
    c10: -8.990726e-01
    c11: 1.508775e+00
    k_c: 1.220561e+00
    x_r_mean: 3.115207e-02
