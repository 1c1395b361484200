"""combined_controller: Eqn 71 feedforward plus a Kalman filter on the model error.

For cycle k it needs the cycle's reference, measured operating point (speed, equivalence
ratios, P_IVC, T_IVC, EGR estimate), and the measured CA50 and applied SOI of cycle k - 1, which
update the model-error estimate first (see dualfuel_ros.control.combined).

    ros2 run dualfuel_ros combined_controller --ros-args -p noise_sd:=0.5
"""

from __future__ import annotations

import math

from std_msgs.msg import Float64

from dualfuel_ros.control.combined import CombinedController, FilterSettings
from dualfuel_ros.control.supervisor import FeedbackSupervisor
from dualfuel_ros.nodes import topics
from dualfuel_ros.nodes.common import CYCLE_PUB_QOS, float_param, int_param, run_node
from dualfuel_ros.nodes.controller_base import SoiControllerNode


class CombinedNode(SoiControllerNode):
    """The combined law on the paper's controllers' signals, with their guard and fallbacks."""

    SOI_TOPIC = topics.COMBINED_SOI
    INPUTS = {"ca50_ref": topics.CA50_REF, "speed": topics.SPEED, "phi_ng": topics.PHI_NG,
              "phi_di": topics.PHI_DI, "p_ivc": topics.P_IVC, "t_ivc": topics.T_IVC,
              "egr": topics.EGR_ESTIMATE, "ca50": topics.CA50_MEASURED,
              "soi_applied": topics.SOI_APPLIED}
    LAGS = {topics.CA50_MEASURED: 1, topics.SOI_APPLIED: 1}

    def __init__(self, **kwargs):
        super().__init__("combined_controller", **kwargs)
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
            initial_sd=float_param(self, "initial_sd", d.initial_sd, "model error before the "
                                   "first measurement, sqrt(P0)", 0.0, 10.0, "CAD"),
            outlier_gate=float_param(self, "outlier_gate", d.outlier_gate, "innovations beyond "
                                     "this many standard deviations are not used (0 = off)",
                                     0.0, 100.0),
            outlier_limit=int_param(self, "outlier_limit", d.outlier_limit, "consecutive "
                                    "outliers taken as a real change (filter re-initialised)",
                                    1, 1000))
        self.law = CombinedController(self.coeffs, settings, self.actuator,
                                      soi_initial=self.soi_initial)
        self.supervisor = FeedbackSupervisor(loss_cycles=int_param(
            self, "feedback_loss_cycles", 3, "cycles without a valid CA50 after which the "
            "feedback counts as lost (the feedforward part stays in charge)", 1, 1000))
        self.pub_offset = self.create_publisher(Float64, topics.COMBINED_OFFSET, CYCLE_PUB_QOS)

    def compute(self, k, named):
        """Measurement update from cycle k - 1, then the command of cycle k."""
        notes = []
        y = named.pop("ca50")
        u_applied = named.pop("soi_applied")
        if y is not None and self.law.pending:
            valid = self.guard.check("ca50", y).ok
            if self.supervisor.feedback(valid) == "returned":
                notes.append("CA50 feedback returned: filter resumed")
            self.law.observe(y if valid else math.nan, u_applied)
            if not valid:
                notes.append(f"no valid CA50 for cycle {k - 1} ({y!r}): offset held")
        result = self._command(k, named, notes)
        self.pub_offset.publish(Float64(data=self.law.offset))
        return result

    def _command(self, k, named, notes):
        x, problems, hold = self.usable_inputs(k, named)
        if hold:
            self.law.motored()
            return hold
        notes += problems
        try:
            soi, saturated = self.law.command(x["ca50_ref"], x["speed"], max(x["phi_ng"], 1e-6),
                                              x["phi_di"], x["egr"], x["p_ivc"], x["t_ivc"])
        except ValueError as exc:
            return self.soi, "warn", f"cycle {k}: {exc}: holding SOI"
        if self.supervisor.fallback:
            notes.append(f"CA50 feedback lost for {self.supervisor.missing} cycles: feedforward "
                         f"with the last model-error offset {self.law.offset:+.2f} CAD")
        if saturated:
            notes.append(f"SOI saturated at {soi:.1f} CAD (the filter uses the applied SOI)")
        if notes:
            return soi, "warn", f"cycle {k}: " + "; ".join(notes)
        return soi, "ok", "controlling"


def main(args=None):
    """Entry point of the ``combined_controller`` executable."""
    return run_node(CombinedNode, "combined_controller", args)


if __name__ == "__main__":
    raise SystemExit(main())
