# CA50 model (Eqn 22) calibrated by `dualfuel calibrate`: Levenberg-Marquardt, objective ca50.
# Data: virtual engine, 1054 Latin-hypercube points over the operating box, seed 0; 211 points held out.
# Held-out errors: CA50 SD 0.2964 CAD, max 1.2785 CAD; SOC SD 2.0787 CAD, max 9.6720 CAD.
# Units: pressure bar, temperature K, speed rpm, fractions 0-1, angles CAD.
# x_r_mean is the mean residual gas fraction of the fitted points.
/**:
  ros__parameters:
    c1: 5.631475e-03
    c2: 1.477147e-03
    c3: 1.226429e+00
    c4: 2.877601e-02
    c5: 3.400054e+03
    c6: -5.590618e-01
    c8: -1.319588e+00
    c9: -6.598272e-01
    c10: -8.991132e-01
    c11: 1.508755e+00
    k_c: 1.220293e+00
    x_r_mean: 3.114850e-02
