"""What the two SOI controllers share: actuator parameters, injector selection, input guards."""

from __future__ import annotations

import math

from rclpy.node import Node
from std_msgs.msg import Float64

from dualfuel_ros.control.actuator import SoiActuator
from dualfuel_ros.control.input_guard import InputGuard
from dualfuel_ros.nodes import topics
from dualfuel_ros.nodes.common import (CYCLE_PUB_QOS, CycleSubscription, Health, bool_param,
                                       declare_model_coefficients, float_param)
from dualfuel_ros.nodes.cycle_sync import CycleAssembler


class SoiControllerNode(Node):
    """Base of the controllers: subclasses name their inputs and implement ``compute``."""

    SOI_TOPIC = ""
    INPUTS: dict = {}   # signal name -> topic
    LAGS: dict = {}

    def __init__(self, name: str, **kwargs):
        super().__init__(name, **kwargs)
        self.coeffs = declare_model_coefficients(self)
        self.actuator = SoiActuator(
            soi_min=float_param(self, "soi_min", -25.0, "earliest SOI the controller commands", -45.0, 25.0, "CAD aTDC"),
            soi_max=float_param(self, "soi_max", 5.0, "latest SOI the controller commands", -45.0, 25.0, "CAD aTDC"),
            resolution=float_param(self, "soi_resolution", 0.1, "SOI command resolution (0 = none)", 0.0, 1.0, "CAD"))
        self.drive = bool_param(self, "drive_injector", True, "publish on /engine/soi_cmd; false = shadow "
                                "mode, only /control/<name>/soi")
        self.soi_initial = float_param(self, "soi_initial", -5.0, "SOI sent while the engine is motored "
                                       "and before the first computed command", -45.0, 25.0, "CAD aTDC")
        self.soi = self.soi_initial
        self.guard = InputGuard()
        self.pub_soi = self.create_publisher(Float64, self.SOI_TOPIC, CYCLE_PUB_QOS)
        self.pub_cmd = self.create_publisher(Float64, topics.SOI_CMD, CYCLE_PUB_QOS) if self.drive else None
        self.input_topics, lags = self.inputs()
        self.cycles = CycleAssembler(list(self.input_topics.values()), lags)
        self.subs = [CycleSubscription(self, Float64, t, lambda m, t=t: self._on(t, m.data))
                     for t in self.input_topics.values()]
        self.health = Health(self)
        self.health.set("ok", f"waiting for {', '.join(s.topic_name for s in self.subs)}",
                        mode="driving injector" if self.drive else "shadow")

    def _on(self, topic, value):
        for k, values in self.cycles.add(topic, value):
            named = {name: values[t] for name, t in self.input_topics.items()}
            soi, level, message = self.compute(k, named)
            self.soi = soi
            self.pub_soi.publish(Float64(data=soi))
            if self.pub_cmd is not None:
                self.pub_cmd.publish(Float64(data=soi))
            self.health.set(level, message, cycle=k, soi=f"{soi:.1f}")

    def inputs(self) -> tuple[dict, dict]:
        """(signal name -> topic, topic -> lag) of the cycle this controller assembles."""
        return dict(self.INPUTS), dict(self.LAGS)

    def usable_inputs(self, k: int, named: dict):
        """The cycle's inputs after the plausibility guard: (inputs, problems, hold).

        ``hold`` is None, or the (soi, level, message) to answer with instead of computing: the
        engine is motored (no fuel), or an input has had no valid value yet. Rejected values are
        replaced by their last good value and named in ``problems``.
        """
        if named["phi_ng"] <= 0.0 and named["phi_di"] <= 0.0 and math.isfinite(named["phi_di"]):
            return {}, [], (self.soi, "ok", f"cycle {k}: motored, holding SOI")
        x, problems = {}, []
        for name, value in named.items():
            if value is None:
                continue
            res = self.guard.check(name, value)
            x[name] = res.value
            if not res.ok:
                problems.append(res.reason)
        if x.get("phi_di", 0.0) <= 0.0 or any(math.isnan(v) for v in x.values()):
            return x, problems, (self.soi, "warn",
                                 f"cycle {k}: no valid input yet ({'; '.join(problems)}): holding SOI")
        return x, problems, None
