# Six cylinders balanced from the default imbalance: every cylinder's adaptive controller starts
# from the same nominal model parameters and must bring its cylinder to the reference; the
# feedforward controller (one SOI model for all, each cylinder's own IVC state) shows the spread.
name: six_cylinder_balancing
description: "Six cylinders from the default imbalance: CA50 reference 8 CAD, step to 10 CAD at 3 s"
duration: 6.0   # s
seed: 0
cylinders: 6
cylinder_variation:   # the defaults, spelled out (SD over the cylinders)
  injector_timing: 0.5      # CAD
  pilot_quantity: 4.0       # %
  compression_ratio: 0.15
  egr_maldistribution: 8.0  # %
  ng_maldistribution: 4.0   # %
  wall_temperature: 10.0    # K
  seed: 0
controllers: [adaptive, feedforward, combined]
shadow: true
calibration: {adaptive: table2, feedforward: table2}   # the paper's laws on Table 2; combined on the default
initial:
  speed: 1200   # rpm
  p_im_gauge: 2   # bar gauge
  t_im: 300   # K
  phi_di: 0.4
  phi_ng: 0.4
  egr: 0.25
  ca50_ref: 8   # CAD aTDC
changes:
  - at: 3.0
    ramp: 0
    set: {ca50_ref: 10}
