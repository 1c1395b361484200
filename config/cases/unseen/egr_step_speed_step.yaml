# Unseen case (not in Table A, same kind): a large EGR step down 0.5 -> 0.1 at 4 s, then a
# speed step 1200 -> 1500 rpm at 6 s (issue 19's "large EGR step down followed by a speed step")
name: egr_step_speed_step
description: "Unseen: EGR step 0.5 -> 0.1 at 4 s, speed step 1200 -> 1500 rpm at 6 s"
duration: 9.0   # s
seed: 0
controllers: [combined]
shadow: false
initial:
  speed: 1200   # rpm
  p_im_gauge: 2   # bar gauge
  t_im: 300   # K
  phi_di: 0.4
  phi_ng: 0.4
  egr: 0.5   # mass fraction
  ca50_ref: 8   # CAD aTDC
changes:
  - at: 4.0
    ramp: 0   # s (step)
    set: {egr: 0.1}
  - at: 6.0
    ramp: 0   # s (step)
    set: {speed: 1500}
plant:
  sensors: ideal   # exact sensors, as Table A's cases: the transient targets (settling in a
  # 0.1-CAD band) are checked without input noise (default sensors: docs/case_files.md)
