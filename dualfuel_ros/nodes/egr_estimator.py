"""egr_estimator: EGR fraction from the O2 sensors, Eqn 69, one estimate per engine cycle.

A cycle's estimate is published once its ambient, intake and exhaust O2 readings have all
arrived. Run it alone with::

    ros2 run dualfuel_ros egr_estimator --ros-args -p egr_initial:=0.25
"""

from __future__ import annotations

from rclpy.node import Node
from std_msgs.msg import Float64

from dualfuel_ros.control.steps import EgrStep
from dualfuel_ros.nodes import topics
from dualfuel_ros.nodes.common import (
    CYCLE_PUB_QOS,
    AfterSoi,
    CycleGc,
    CycleSubscription,
    Health,
    float_bytes,
    float_param,
    float_value,
    run_node,
)
from dualfuel_ros.nodes.cycle_sync import CycleAssembler

INPUTS = (topics.O2_AMBIENT, topics.O2_INTAKE, topics.O2_EXHAUST)


class EgrEstimatorNode(Node):
    """The EGR estimator node (see the module docstring).

    Its inputs and estimate are serialised std_msgs/Float64 (raw subscriptions,
    :func:`float_bytes`); alone in a process it collects garbage after each estimate
    (:class:`CycleGc`).
    """

    CYCLE_GC = True

    def __init__(self, **kwargs):
        super().__init__("egr_estimator", **kwargs)
        self.step = EgrStep(
            egr_initial=float_param(self, "egr_initial", 0.0, "estimate held until Eqn 69 is "
                                    "defined (e.g. while the engine is motored)", 0.0, 0.9),
            egr_max=float_param(self, "egr_max", 0.9, "estimates are clipped to [0, egr_max]",
                                0.01, 0.95))
        self.pub = self.create_publisher(Float64, topics.EGR_ESTIMATE, CYCLE_PUB_QOS)
        self.cycles = CycleAssembler(INPUTS)
        self.subs = [CycleSubscription(self, Float64, t,
                                       lambda m, t=t: self._on(t, float_value(m)), raw=True)
                     for t in INPUTS]
        self.health = Health(self)
        self.health.set("ok", "waiting for O2 sensors")

    def _on(self, topic, value):
        for k, v in self.cycles.add(topic, value):
            egr, level, message = self.step.step(k, *(v[t] for t in INPUTS))
            self.pub.publish(float_bytes(egr))
            # its diagnostics: after the plant has booked the SOI this estimate leads to
            AfterSoi.run(lambda k=k, egr=egr, level=level, message=message:
                         self._report(k, egr, level, message))

    def _report(self, k: int, egr: float, level: str, message: str) -> None:
        self.health.set(level, message, cycle=k, egr=f"{egr:.4f}")
        CycleGc.between_cycles(self)


def main(args=None):
    """Run the EGR estimator node until shutdown; return the exit status."""
    return run_node(EgrEstimatorNode, "egr_estimator", args)


if __name__ == "__main__":
    raise SystemExit(main())
