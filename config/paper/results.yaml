# The paper's reported results (section "Simulation and Analysis" and "Discussion of Measurement
# Errors"), typed in once, each with the sentence it came from. Condition 1 is the first operating
# condition (0-5 s), condition 2 the second (after the change at 5 s). Metrics:
#   settling_cycles, overshoot (CAD), steady_state_error (adaptive: [min, max]; feedforward: value),
#   transient_min / transient_max (CA50, CAD aTDC), error_sd / error_max (noise test).
- {case: case1, condition: 1, controller: adaptive, metric: settling_cycles, value: 5,
   sentence: "In the first 5 seconds, both control systems reach their steady states in 5 cycles."}
- {case: case1, condition: 1, controller: feedforward, metric: settling_cycles, value: 5,
   sentence: "In the first 5 seconds, both control systems reach their steady states in 5 cycles."}
- {case: case1, condition: 1, controller: adaptive, metric: overshoot, value: 0.8,
   sentence: "The adaptive controller has a 0.8 CAD overshoot, and the steady state error varies from -0.075 to 0.035 CAD during steady state."}
- {case: case1, condition: 1, controller: adaptive, metric: steady_state_error, value: [-0.075, 0.035],
   sentence: "The adaptive controller has a 0.8 CAD overshoot, and the steady state error varies from -0.075 to 0.035 CAD during steady state."}
- {case: case1, condition: 1, controller: feedforward, metric: steady_state_error, value: -0.42,
   sentence: "In contrast, the open-loop controller has a -0.42 CAD steady state error without overshoot."}
- {case: case1, condition: 1, controller: feedforward, metric: overshoot, value: 0.0,
   sentence: "In contrast, the open-loop controller has a -0.42 CAD steady state error without overshoot."}
- {case: case1, condition: 2, controller: adaptive, metric: settling_cycles, value: 2,
   sentence: "After the transient, the CA50 from the adaptive control case reaches steady state in 2 cycles with a 0.27 CAD overshoot, and the steady state error is from -0.1 to 0.04 CAD."}
- {case: case1, condition: 2, controller: adaptive, metric: overshoot, value: 0.27,
   sentence: "After the transient, the CA50 from the adaptive control case reaches steady state in 2 cycles with a 0.27 CAD overshoot, and the steady state error is from -0.1 to 0.04 CAD."}
- {case: case1, condition: 2, controller: adaptive, metric: steady_state_error, value: [-0.1, 0.04],
   sentence: "After the transient, the CA50 from the adaptive control case reaches steady state in 2 cycles with a 0.27 CAD overshoot, and the steady state error is from -0.1 to 0.04 CAD."}
- {case: case1, condition: 2, controller: feedforward, metric: overshoot, value: 0.0,
   sentence: "The open-loop controller does not have overshoot, and the steady state error is -0.30 CAD."}
- {case: case1, condition: 2, controller: feedforward, metric: steady_state_error, value: -0.30,
   sentence: "The open-loop controller does not have overshoot, and the steady state error is -0.30 CAD."}

- {case: case2, condition: 1, controller: adaptive, metric: settling_cycles, value: 5,
   sentence: "In the first 5 seconds, both control systems can reach their steady states in 5 cycles."}
- {case: case2, condition: 1, controller: feedforward, metric: settling_cycles, value: 5,
   sentence: "In the first 5 seconds, both control systems can reach their steady states in 5 cycles."}
- {case: case2, condition: 1, controller: adaptive, metric: overshoot, value: 0.801,
   sentence: "The overshoot in the adaptive control system is 0.801 CAD."}
- {case: case2, condition: 1, controller: adaptive, metric: steady_state_error, value: [-0.073, 0.030],
   sentence: "The steady state error mainly from the SOI precision is -0.073 – 0.030 CAD."}
- {case: case2, condition: 1, controller: feedforward, metric: steady_state_error, value: -0.420,
   sentence: "Different from adaptive controller, the steady state in the open-loop control system is -0.420 CAD."}
- {case: case2, condition: 2, controller: adaptive, metric: settling_cycles, value: 2, after_ramp: true,
   sentence: "Both control strategies have reached their steady state in 2 cycles after the transient."}
- {case: case2, condition: 2, controller: feedforward, metric: settling_cycles, value: 2, after_ramp: true,
   sentence: "Both control strategies have reached their steady state in 2 cycles after the transient."}
- {case: case2, condition: 2, controller: adaptive, metric: steady_state_error, value: [-0.033, 0.077],
   sentence: "The steady state errors are -0.033 – 0.077 CAD and -0.912 CAD in adaptive control system and open-loop control system, respectively."}
- {case: case2, condition: 2, controller: feedforward, metric: steady_state_error, value: -0.912,
   sentence: "The steady state errors are -0.033 – 0.077 CAD and -0.912 CAD in adaptive control system and open-loop control system, respectively."}

- {case: case3, condition: 1, controller: adaptive, metric: steady_state_error, value: [-0.031, 0.071],
   sentence: "During the first 5 seconds, the error is fairly low with only a steady state error of -0.031 to 0.071 CAD with adaptive control system and -0.33 CAD steady state error with open-loop control."}
- {case: case3, condition: 1, controller: feedforward, metric: steady_state_error, value: -0.33,
   sentence: "During the first 5 seconds, the error is fairly low with only a steady state error of -0.031 to 0.071 CAD with adaptive control system and -0.33 CAD steady state error with open-loop control."}
- {case: case3, condition: 2, controller: adaptive, metric: settling_cycles, value: 5, after_ramp: true,
   sentence: "After the transient, the CA50s from both systems take about 5 cycles to reach the new steady states but have errors of -0.103 to 0.004 CAD with adaptive control and -0.328 CAD with the open-loop strategy."}
- {case: case3, condition: 2, controller: feedforward, metric: settling_cycles, value: 5, after_ramp: true,
   sentence: "After the transient, the CA50s from both systems take about 5 cycles to reach the new steady states but have errors of -0.103 to 0.004 CAD with adaptive control and -0.328 CAD with the open-loop strategy."}
- {case: case3, condition: 2, controller: adaptive, metric: steady_state_error, value: [-0.103, 0.004],
   sentence: "After the transient, the CA50s from both systems take about 5 cycles to reach the new steady states but have errors of -0.103 to 0.004 CAD with adaptive control and -0.328 CAD with the open-loop strategy."}
- {case: case3, condition: 2, controller: feedforward, metric: steady_state_error, value: -0.328,
   sentence: "After the transient, the CA50s from both systems take about 5 cycles to reach the new steady states but have errors of -0.103 to 0.004 CAD with adaptive control and -0.328 CAD with the open-loop strategy."}

- {case: case4, condition: 1, controller: adaptive, metric: steady_state_error, value: [-0.074, 0.040],
   sentence: "Steady state errors prior to the transient at 5 seconds are low at -0.074 – 0.040 CAD for adaptive control and -0.167 CAD for open-loop control."}
- {case: case4, condition: 1, controller: feedforward, metric: steady_state_error, value: -0.167,
   sentence: "Steady state errors prior to the transient at 5 seconds are low at -0.074 – 0.040 CAD for adaptive control and -0.167 CAD for open-loop control."}
- {case: case4, condition: 2, controller: adaptive, metric: settling_cycles, value: 10,
   sentence: "Thus, it takes about 10 cycles for the adaptive controller adjust to the ramp change in EGR fraction."}
- {case: case4, condition: 2, controller: adaptive, metric: overshoot, value: 1.332,
   sentence: "After a 1.332 CAD overshoot from 5.7 to 5.8 seconds, the actual CA50 backs to a steady state around 8 CAD in 10 cycles."}
- {case: case4, condition: 2, controller: feedforward, metric: transient_min, value: 6.25,
   sentence: "Unlike the adaptive controller, the CA50 with open-loop control decreases from 5 to 5.5 second with its lowest value 6.25 CAD, and then jumps to a high of 9.20 CAD at 5.9 seconds."}
- {case: case4, condition: 2, controller: feedforward, metric: transient_max, value: 9.20,
   sentence: "Unlike the adaptive controller, the CA50 with open-loop control decreases from 5 to 5.5 second with its lowest value 6.25 CAD, and then jumps to a high of 9.20 CAD at 5.9 seconds."}
- {case: case4, condition: 2, controller: adaptive, metric: steady_state_error, value: [-0.058, 0.045],
   sentence: "After the transient, the steady state error is again low and ranges from -0.058 CAD to 0.045 CAD with adaptive control system and is 0.875 CAD with open-loop control."}
- {case: case4, condition: 2, controller: feedforward, metric: steady_state_error, value: 0.875,
   sentence: "After the transient, the steady state error is again low and ranges from -0.058 CAD to 0.045 CAD with adaptive control system and is 0.875 CAD with open-loop control."}

- {case: case5, condition: 1, controller: adaptive, metric: settling_cycles, value: 5,
   sentence: "Similar to Case 2 and Case 3, CA50 in the adaptive control system achieves its steady state in 5 cycles with an overshoot 0.603 CAD."}
- {case: case5, condition: 1, controller: adaptive, metric: overshoot, value: 0.603,
   sentence: "Similar to Case 2 and Case 3, CA50 in the adaptive control system achieves its steady state in 5 cycles with an overshoot 0.603 CAD."}
- {case: case5, condition: 1, controller: adaptive, metric: steady_state_error, value: [-0.033, 0.072],
   sentence: "The steady state error is from -0.033 to 0.072 CAD."}
- {case: case5, condition: 1, controller: feedforward, metric: steady_state_error, value: -0.332,
   sentence: "Meanwhile, the open-loop control system has an error -0.332 CAD."}
- {case: case5, condition: 2, controller: feedforward, metric: transient_min, value: 7.307,
   sentence: "The CA50 in the open-loop system moved from 7.669 to 7.307 CAD during the transient with the maximum error is -0.836 CAD."}
- {case: case5, condition: 2, controller: feedforward, metric: transient_max, value: 7.669,
   sentence: "The CA50 in the open-loop system moved from 7.669 to 7.307 CAD during the transient with the maximum error is -0.836 CAD."}
- {case: case5, condition: 2, controller: adaptive, metric: steady_state_error, value: [-0.063, 0.046],
   sentence: "The steady states error of adaptive controller and open-loop controller are -0.063 to 0.046 CAD and 0.693 CAD, respectively."}
- {case: case5, condition: 2, controller: feedforward, metric: steady_state_error, value: 0.693,
   sentence: "The steady states error of adaptive controller and open-loop controller are -0.063 to 0.046 CAD and 0.693 CAD, respectively."}

- {case: case6, condition: 1, controller: adaptive, metric: steady_state_error, value: [-0.026, 0.079],
   sentence: "In the first operating condition before 5 second, the steady state error of adaptive control system is from -0.026 to 0.079 CAD, while this error is 0.242 CAD for the open-loop control system."}
- {case: case6, condition: 1, controller: feedforward, metric: steady_state_error, value: 0.242,
   sentence: "In the first operating condition before 5 second, the steady state error of adaptive control system is from -0.026 to 0.079 CAD, while this error is 0.242 CAD for the open-loop control system."}
- {case: case6, condition: 2, controller: adaptive, metric: transient_max, value: 9.521,
   sentence: "The CA50 achieved with the adaptive controller reaches its peak value of 9.521 CAD at 5.7 second and goes back to steady state after."}
- {case: case6, condition: 2, controller: feedforward, metric: transient_min, value: 6.08,
   sentence: "In the open-loop control system, the CA50 drops to a minimum of 6.08 CAD at 5.4 second and jumps to a maximum value of 9.90 CAD at 5.8 seconds."}
- {case: case6, condition: 2, controller: feedforward, metric: transient_max, value: 9.90,
   sentence: "In the open-loop control system, the CA50 drops to a minimum of 6.08 CAD at 5.4 second and jumps to a maximum value of 9.90 CAD at 5.8 seconds."}
- {case: case6, condition: 2, controller: adaptive, metric: steady_state_error, value: [-0.049, 0.032],
   sentence: "After the transient, the steady state error in adaptive control system is -0.049 to 0.032, while the open-loop controller has a steady state error is 1.394 CAD."}
- {case: case6, condition: 2, controller: feedforward, metric: steady_state_error, value: 1.394,
   sentence: "After the transient, the steady state error in adaptive control system is -0.049 to 0.032, while the open-loop controller has a steady state error is 1.394 CAD."}

- {case: noise, condition: 1, controller: adaptive, metric: error_sd, value: 0.8512,
   sentence: "The standard deviation of the actual CA50 error is 0.8512 CAD and the maximum error is 2.1766 CAD during the 10 second test."}
- {case: noise, condition: 1, controller: adaptive, metric: error_max, value: 2.1766,
   sentence: "The standard deviation of the actual CA50 error is 0.8512 CAD and the maximum error is 2.1766 CAD during the 10 second test."}
