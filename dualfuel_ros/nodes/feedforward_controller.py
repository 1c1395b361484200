"""feedforward_controller: model-based SOI, Eqn 71, from the measured IVC state, the EGR estimate
and the reference CA50.

    ros2 run dualfuel_ros feedforward_controller --ros-args --params-file config/params/model_paper.yaml
"""

from __future__ import annotations

from dualfuel_ros.control.feedforward import FeedforwardController
from dualfuel_ros.nodes import topics
from dualfuel_ros.nodes.common import run_node
from dualfuel_ros.nodes.controller_base import SoiControllerNode


class FeedforwardNode(SoiControllerNode):
    SOI_TOPIC = topics.FEEDFORWARD_SOI
    INPUTS = {"ca50_ref": topics.CA50_REF, "speed": topics.SPEED, "phi_ng": topics.PHI_NG,
              "phi_di": topics.PHI_DI, "p_ivc": topics.P_IVC, "t_ivc": topics.T_IVC,
              "egr": topics.EGR_ESTIMATE}

    def __init__(self, **kwargs):
        super().__init__("feedforward_controller", **kwargs)
        self.law = FeedforwardController(self.coeffs, self.actuator, soi_initial=self.soi_initial)

    def compute(self, k, named):
        x, problems, hold = self.usable_inputs(k, named)
        if hold:
            return hold
        phi_ng = max(x["phi_ng"], 1e-6)
        try:
            soi, saturated = self.law.command(x["ca50_ref"], x["speed"], phi_ng, x["phi_di"], x["egr"],
                                              x["p_ivc"], x["t_ivc"])
        except ValueError as exc:
            return self.soi, "warn", f"cycle {k}: {exc}: holding SOI"
        if problems:
            return soi, "warn", f"cycle {k}: " + "; ".join(problems)
        if saturated:
            return soi, "warn", f"cycle {k}: SOI saturated at {soi:.1f} CAD"
        return soi, "ok", "controlling"


def main(args=None):
    return run_node(FeedforwardNode, "feedforward_controller", args)


if __name__ == "__main__":
    raise SystemExit(main())
