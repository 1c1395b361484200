# The limit supervisor's predictive bound (issue 21 item 4): Table A case 1's operating point
# with the peak-pressure limit at 230 bar; the reference CA50 12 CAD aTDC (about 187 bar) steps
# to 2 CAD aTDC (about 260 bar) at 2 s. The predictive bound stops CA50 where the limit would be
# reached, so no fired cycle goes beyond 230 bar (the reactive law alone lets the first cycles
# at the new reference through).
name: p_max_advance
description: "limits {p_max: 230}: reference CA50 12, then 2 (infeasible) at 2 s"
duration: 4.0   # s
seed: 0
controllers: [adaptive, feedforward, combined]
shadow: true
limits: {p_max: 230}   # bar; dp_max and ringing_intensity: the engine's (15 bar/CAD, 5 MW/m^2)
initial:
  speed: 1200   # rpm
  p_im_gauge: 2   # bar gauge
  t_im: 300   # K
  phi_di: 0.4
  phi_ng: 0.4
  egr: 0.25
  ca50_ref: 12   # CAD aTDC: inside the limit
changes:
  - at: 2.0
    ramp: 0
    set: {ca50_ref: 2}   # beyond the 230-bar limit
