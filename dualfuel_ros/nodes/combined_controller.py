"""combined_controller: Eqn 71 feedforward plus a Kalman filter on the model error.

For cycle k it needs the cycle's reference, measured operating point (speed, equivalence
ratios, P_IVC, T_IVC, EGR estimate), and the measured CA50 and applied SOI of cycle k - 1, which
update the model-error estimate first (see dualfuel_ros.control.combined). The per-cycle logic
is ``dualfuel_ros.control.steps.CombinedStep``.

    ros2 run dualfuel_ros combined_controller --ros-args -p noise_sd:=0.5
"""

from __future__ import annotations

from dualfuel_ros.control.combined import FilterSettings
from dualfuel_ros.control.steps import CombinedStep
from dualfuel_ros.nodes.common import bool_param, float_param, int_param, run_node
from dualfuel_ros.nodes.controller_base import SoiControllerNode


class CombinedNode(SoiControllerNode):
    """The combined controller node (see the module docstring)."""

    CONTROLLER = "combined"

    def __init__(self, **kwargs):
        super().__init__("combined_controller", **kwargs)
        from dualfuel_ros.control.characteristics import CHARACTERISTICS
        from dualfuel_ros.nodes.common import CalibrationInput
        names = [n for n, c in CHARACTERISTICS.items()
                 if c.owner == "combined_controller" and c.writable]
        self.calibration = CalibrationInput(self, names)
        step = self.step.step

        def calibrated_step(k, named):
            for event in self.calibration.apply(cycle=k):  # effective from this cycle
                self.step.law.calibrate(event.name, event.value)
            return step(k, named)

        self.step.step = calibrated_step

    def make_step(self, coeffs, actuator, soi_initial):
        """Build the step from this node's filter parameters."""
        d = FilterSettings()
        settings = FilterSettings(
            noise_sd=float_param(self, "noise_sd", d.noise_sd, "white part of the measured CA50 "
                                 "(sensor noise and cycle-to-cycle variability), sqrt(r)",
                                 0.001, 10.0, "CAD"),
            drift_sd=float_param(self, "drift_sd", d.drift_sd, "steady drift of the model error "
                                 "per cycle, sqrt(q0)", 0.0001, 10.0, "CAD"),
            model_change_gain=float_param(self, "model_change_gain", d.model_change_gain,
                                          "model-error change per CAD the model's prediction "
                                          "moves (rho)", 0.0, 100.0),
            rate_decay=float_param(self, "rate_decay", d.rate_decay, "decay per cycle of the "
                                   "model error's drift rate (phi)", 0.0, 0.99),
            rate_change_gain=float_param(self, "rate_change_gain", d.rate_change_gain,
                                         "drift-rate change per CAD the model's prediction "
                                         "moves (rho_s; 0 = scalar filter)", 0.0, 100.0),
            initial_sd=float_param(self, "initial_sd", d.initial_sd, "model error before the "
                                   "first measurement, sqrt(P0)", 0.0, 10.0, "CAD"),
            outlier_gate=float_param(self, "outlier_gate", d.outlier_gate, "innovations beyond "
                                     "this many standard deviations are not used (0 = off)",
                                     0.0, 100.0),
            outlier_limit=int_param(self, "outlier_limit", d.outlier_limit, "consecutive "
                                    "outliers taken as a real change (filter re-initialised)",
                                    1, 1000),
            noise_window=int_param(self, "noise_window", d.noise_window, "cycles of input changes "
                                   "each input's noise SD is estimated from", 3, 10000),
            noise_prior=int_param(self, "noise_prior", d.noise_prior, "weight, in cycles of "
                                  "changes, of the nominal sensor noise (NOMINAL_INPUT_NOISE) "
                                  "in each input's noise estimate (0 = none)", 0, 10000),
            input_gain=float_param(self, "input_gain", d.input_gain, "smoothing gain of a "
                                   "measured input inside its noise band (1 = no smoothing)",
                                   0.001, 1.0),
            input_gate=float_param(self, "input_gate", d.input_gate, "noise band of a measured "
                                   "input, in its noise SDs: a move beyond it is operating-point "
                                   "motion (0 = every change is motion)", 0.0, 100.0),
            map_rate=float_param(self, "map_rate", d.map_rate, "share of the filter's local "
                                 "model-error estimate moved into the speed x EGR map per cycle "
                                 "(0 = no map)", 0.0, 1.0),
            map_gain=float_param(self, "map_gain", d.map_gain, "the map learns once the "
                                 "filter's gain is at most this", 0.0, 1.0),
            map_limit=float_param(self, "map_limit", d.map_limit, "bound of each cell of the "
                                  "model-error map", 0.0, 50.0, "CAD"),
            map_freeze=bool_param(self, "map_freeze", d.map_freeze, "apply the model-error map "
                                  "but learn nothing (also the characteristic "
                                  "combined_map_freeze)"),
            lag_compensation=bool_param(self, "lag_compensation", d.lag_compensation,
                                        "undo the nominal O2-sensor response time "
                                        "(NOMINAL_INPUT_LAG) in the EGR estimate while it shows "
                                        "the sensors' nominal noise"))
        loss = int_param(self, "feedback_loss_cycles", 3, "cycles without a valid CA50 after "
                         "which the feedback counts as lost (the feedforward part stays in "
                         "charge)", 1, 1000)
        return CombinedStep(coeffs, actuator, soi_initial, settings, loss, geometry=self.geometry)


def main(args=None):
    """Entry point of the ``combined_controller`` executable."""
    return run_node(CombinedNode, "combined_controller", args)


if __name__ == "__main__":
    raise SystemExit(main())
