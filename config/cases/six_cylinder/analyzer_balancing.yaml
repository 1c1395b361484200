# Six cylinders balanced from the default imbalance, each adaptive controller closed on the CA50
# its own cylinder's combustion_analyzer computes from that cylinder's measured pressure trace
# (one analyzer node per cylinder under /cyl<i>, the sensor chain at its default errors). The
# feedforward controller runs in shadow mode: the fallback when an analyzer gives no CA50.
name: six_cylinder_analyzer_balancing
description: "Six cylinders, CA50 from the combustion analyzers: reference 8 CAD, step to 10 CAD at 3 s"
duration: 6.0   # s
seed: 0
cylinders: 6
cylinder_variation: {seed: 0}   # the default deviations (docs/case_files.md)
ca50_source: analyzer   # the plant publishes no CA50 sensor reading for any cylinder
controllers: [adaptive]
shadow: true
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
plant:
  sensors:
    cylinder_pressure: {}   # the defaults of dualfuel_ros/engine/pressure_sensor.py
