# Table 3 of Sui, Pulpeiro Gonzalez and Hall, "Modelling and Control of Combustion Phasing in
# Dual-Fuel Compression Ignition Engines", fitted to the authors' GT-ISE engine model.
# Units the coefficients assume: pressure in bar, temperature in K, speed in rpm, EGR and X_r as
# fractions 0-1, angles in CAD. c7 of Eqn 9 is folded into c11 (Eqn 16).
# x_r_mean is the mean residual gas fraction used by the feedforward law (Eqn 71).
/**:
  ros__parameters:
    c1: 1.0504e-04
    c2: 1.4958e-04
    c3: 0.2284
    c4: -0.2604
    c5: 9591.9
    c6: -0.5962
    c8: 0.8292
    c9: 0.0522
    c10: -0.9682
    c11: 1.3359
    k_c: 1.0546
    x_r_mean: 0.0329
