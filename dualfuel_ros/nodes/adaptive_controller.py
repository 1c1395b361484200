"""adaptive_controller: adaptive feedback SOI, Eqns 29, 40 and 41, from the measured CA50.

For cycle k it needs the cycle's reference, speed and equivalence ratios, and the measured CA50
of cycle k - 1 (which updates alpha_bar and beta_bar first).

    ros2 run dualfuel_ros adaptive_controller --ros-args -p error_signal:=prediction
"""

from __future__ import annotations

import math

from std_msgs.msg import Float64

from dualfuel_ros.control.adaptive import AdaptiveController, model_parameters
from dualfuel_ros.nodes import topics
from dualfuel_ros.nodes.common import CYCLE_PUB_QOS, float_param, run_node, str_param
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
        self.pub_alpha = self.create_publisher(Float64, topics.ADAPTIVE_ALPHA, CYCLE_PUB_QOS)
        self.pub_beta = self.create_publisher(Float64, topics.ADAPTIVE_BETA, CYCLE_PUB_QOS)

    def inputs(self):
        """In shadow mode the observer also needs the SOI the injector got in the previous cycle."""
        inputs, lags = super().inputs()
        if not self.drive:
            inputs["soi_applied"] = topics.SOI_CMD
            lags[topics.SOI_CMD] = 1
        return inputs, lags

    def compute(self, k, named):
        notes = []
        y = named.pop("ca50")
        u_applied = named.pop("soi_applied", None)
        if y is not None:
            expected = self.law.pending
            valid = self.guard.check("ca50", y).ok
            if not self.law.observe(y if valid else math.nan, u_applied) and expected:
                notes.append(f"no valid CA50 for cycle {k - 1} ({y!r}): no adaptation")
        result = self._command(k, named, notes)
        self.pub_alpha.publish(Float64(data=self.law.alpha_bar))
        self.pub_beta.publish(Float64(data=self.law.beta_bar))
        return result

    def _command(self, k, named, notes):
        if named["phi_ng"] <= 0.0 and named["phi_di"] <= 0.0 and math.isfinite(named["phi_di"]):
            return self.soi, "ok", f"cycle {k}: motored, holding SOI"
        x, problems = self.guarded(named)
        notes += problems
        if x.get("phi_di", 0.0) <= 0.0 or any(math.isnan(v) for v in x.values()):
            return self.soi, "warn", f"cycle {k}: no valid input yet: holding SOI"
        try:
            soi, saturated = self.law.command(x["ca50_ref"], x["speed"], max(x["phi_ng"], 1e-6), x["phi_di"])
        except ValueError as exc:
            return self.soi, "warn", f"cycle {k}: {exc}: holding SOI"
        if saturated:
            notes.append(f"SOI saturated at {soi:.1f} CAD (observer uses the applied SOI)")
        return soi, ("warn" if notes else "ok"), (f"cycle {k}: " + "; ".join(notes)) if notes else "controlling"


def main(args=None):
    return run_node(AdaptiveNode, "adaptive_controller", args)


if __name__ == "__main__":
    raise SystemExit(main())
