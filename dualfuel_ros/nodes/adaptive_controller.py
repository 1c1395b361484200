"""adaptive_controller: adaptive feedback SOI, Eqns 29, 40 and 41, from the measured CA50.

For cycle k it needs the cycle's reference, speed and equivalence ratios, and the measured CA50
of cycle k - 1 (which updates alpha_bar and beta_bar first).

    ros2 run dualfuel_ros adaptive_controller --ros-args -p error_signal:=prediction
"""

from __future__ import annotations

import math

from std_msgs.msg import Float64

from dualfuel_ros.control.adaptive import AdaptiveController, model_parameters
from dualfuel_ros.control.supervisor import FeedbackSupervisor
from dualfuel_ros.nodes import topics
from dualfuel_ros.nodes.common import CYCLE_PUB_QOS, bool_param, float_param, int_param, run_node, str_param
from dualfuel_ros.nodes.controller_base import SoiControllerNode


class AdaptiveNode(SoiControllerNode):
    SOI_TOPIC = topics.ADAPTIVE_SOI
    INPUTS = {"ca50_ref": topics.CA50_REF, "speed": topics.SPEED, "phi_ng": topics.PHI_NG,
              "phi_di": topics.PHI_DI, "ca50": topics.CA50_MEASURED}
    LAGS = {topics.CA50_MEASURED: 1}

    def __init__(self, **kwargs):
        super().__init__("adaptive_controller", **kwargs)
        error_signal = str_param(self, "error_signal", "reference", "observer error: reference = y - y_d "
                                 "(Eqns 40-41), prediction = y - y_bar (Eqn 30)", AdaptiveController.ERROR_SIGNALS)
        nominal = {name: float_param(self, f"initial.{name}", default, f"operating point at which the "
                                     f"initial alpha_bar, beta_bar are computed from Eqns 24-25: {desc}",
                                     lo, hi, unit)
                   for name, default, desc, lo, hi, unit in (
                       ("soi", -5.0, "SOI", -45.0, 25.0, "CAD aTDC"), ("p_ivc", 3.0, "P_IVC", 0.5, 10.0, "bar"),
                       ("t_ivc", 350.0, "T_IVC", 250.0, 600.0, "K"), ("egr", 0.25, "EGR", 0.0, 0.9, ""))}
        alpha0, beta0 = model_parameters(nominal["soi"], nominal["p_ivc"], nominal["t_ivc"], nominal["egr"],
                                         self.coeffs.x_r_mean, self.coeffs)
        self.law = AdaptiveController(self.coeffs, float(alpha0), float(beta0), self.actuator, error_signal)
        self._realign = False
        self.pub_alpha = self.create_publisher(Float64, topics.ADAPTIVE_ALPHA, CYCLE_PUB_QOS)
        self.pub_beta = self.create_publisher(Float64, topics.ADAPTIVE_BETA, CYCLE_PUB_QOS)

    def inputs(self):
        """Besides the cycle's reference and operating point: the previous cycle's measured CA50
        and the SOI the injector actually applied to it (the observer learns from that SOI, so a
        lost or clamped command, or another controller driving in shadow mode, cannot wind it up);
        with the feedforward fallback, the feedforward controller's SOI of this cycle."""
        self.fallback_enabled = bool_param(
            self, "fallback_to_feedforward", False, "when CA50 feedback is lost, hand the injector "
            "to /control/feedforward/soi (needs the feedforward controller running)")
        self.supervisor = FeedbackSupervisor(
            loss_cycles=int_param(self, "feedback_loss_cycles", 3, "cycles without a valid CA50 after "
                                  "which the feedback counts as lost", 1, 1000),
            decay=float_param(self, "handover_decay", 0.8, "per-cycle decay of the SOI offset that "
                              "makes the handover bumpless", 0.0, 0.99))
        inputs, lags = super().inputs()
        inputs["soi_applied"] = topics.SOI_APPLIED
        lags[topics.SOI_APPLIED] = 1
        if self.fallback_enabled:
            inputs["soi_ff"] = topics.FEEDFORWARD_SOI
        return inputs, lags

    def compute(self, k, named):
        notes = []
        y = named.pop("ca50")
        u_applied = named.pop("soi_applied", None)
        u_ff = named.pop("soi_ff", None)
        if y is not None and self.law.pending:
            valid = self.guard.check("ca50", y).ok
            if self.supervisor.feedback(valid) == "returned":
                self._realign = True  # align to the applied SOI once this cycle's inputs are known
                self.law.observe(math.nan)
            elif not self.law.observe(y if valid else math.nan, u_applied):
                notes.append(f"no valid CA50 for cycle {k - 1} ({y!r}): no adaptation")
        result = self._command(k, named, notes, u_ff)
        self.pub_alpha.publish(Float64(data=self.law.alpha_bar))
        self.pub_beta.publish(Float64(data=self.law.beta_bar))
        return result

    def _command(self, k, named, notes, u_ff=None):
        x, problems, hold = self.usable_inputs(k, named)
        if hold:
            return hold
        notes += problems
        phi_ng = max(x["phi_ng"], 1e-6)
        if self._realign:
            self._realign = False
            self.law.align(self.soi, x["ca50_ref"], x["speed"], phi_ng, x["phi_di"])
            notes.append("CA50 feedback returned: adaptive control resumed from the applied SOI")
        try:
            soi, saturated = self.law.command(x["ca50_ref"], x["speed"], phi_ng, x["phi_di"])
        except ValueError as exc:
            return self.soi, "warn", f"cycle {k}: {exc}: holding SOI"
        if self.supervisor.fallback:
            if self.fallback_enabled and u_ff is not None and math.isfinite(u_ff):
                soi, _ = self.actuator.apply(self.supervisor.command(soi, u_ff))
                notes.append(f"CA50 feedback lost for {self.supervisor.missing} cycles: injector on the "
                             f"feedforward SOI (offset {self.supervisor.offset:+.2f} CAD, decaying)")
            else:
                notes.append(f"CA50 feedback lost for {self.supervisor.missing} cycles: open loop on "
                             "the last adapted parameters")
        if saturated:
            notes.append(f"SOI saturated at {soi:.1f} CAD (observer uses the applied SOI)")
        return soi, ("warn" if notes else "ok"), (f"cycle {k}: " + "; ".join(notes)) if notes else "controlling"


def main(args=None):
    return run_node(AdaptiveNode, "adaptive_controller", args)


if __name__ == "__main__":
    raise SystemExit(main())
