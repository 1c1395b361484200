"""What the SOI controller nodes share: actuator parameters, injector selection, topics.

The per-cycle logic is the registered controller's step (``dualfuel_ros.control.registry``;
the built-in ones in ``dualfuel_ros.control.steps``, also run by the loop without DDS): a node
assembles each cycle's inputs from their topics, calls the step and publishes its SOI and the
descriptor's traces (``control/<name>/<trace>``).
"""

from __future__ import annotations

from rclpy.node import Node
from std_msgs.msg import Float64

from dualfuel_ros.control import registry
from dualfuel_ros.control.actuator import SoiActuator
from dualfuel_ros.control.steps import supervise, use_previous_egr
from dualfuel_ros.engine.description import DEFAULT_ENGINE, load_engine
from dualfuel_ros.nodes import topics
from dualfuel_ros.nodes.common import (
    CYCLE_PUB_QOS,
    AfterSoi,
    CycleGc,
    CycleSubscription,
    Health,
    bool_param,
    declare_limits,
    declare_model_coefficients,
    float_bytes,
    float_param,
    float_value,
    int_param,
    str_param,
)
from dualfuel_ros.nodes.cycle_sync import CycleAssembler


def declare_parameter(node: Node, p: registry.Parameter):
    """Declare the tuning parameter ``p`` of a registry descriptor; return its value.

    Its type is that of the default: float (with ``lo`` ... ``hi``, default the whole real
    line), int, bool or str (with ``choices``).
    """
    if isinstance(p.default, bool):
        return bool_param(node, p.name, p.default, p.description)
    if isinstance(p.default, int):
        return int_param(node, p.name, p.default, p.description,
                         int(p.lo if p.lo is not None else -2**31),
                         int(p.hi if p.hi is not None else 2**31 - 1))
    if isinstance(p.default, float):
        return float_param(node, p.name, p.default, p.description,
                           p.lo if p.lo is not None else -1e300,
                           p.hi if p.hi is not None else 1e300, p.unit)
    return str_param(node, p.name, p.default, p.description, tuple(p.choices) or None)


class SoiControllerNode(Node):
    """Run a registered SOI controller's step as a node: parameters, topics, diagnostics.

    This base declares the model coefficients (default set: the descriptor's calibration) and
    the actuator limits, builds the step (:meth:`make_step`: by default from the descriptor's
    tuning parameters), assembles each cycle's inputs from their topics, calls the step and
    publishes its traces, its SOI and, when driving the injector, the SOI command. A node
    dedicated to one controller sets :attr:`CONTROLLER` and may declare its own parameters in
    :meth:`make_step`.
    """

    CONTROLLER = ""
    """Registry name of the controller this node runs (dedicated nodes)."""

    CYCLE_GC = True
    """Alone in a process, the node collects garbage after publishing a cycle (``CycleGc``)."""

    def __init__(self, name: str, **kwargs):
        super().__init__(name, **kwargs)
        self.controller: registry.Controller = self.describe()
        coeffs = declare_model_coefficients(self, self.controller.calibration)
        actuator = SoiActuator(
            soi_min=float_param(self, "soi_min", -25.0, "earliest SOI the controller commands",
                                -45.0, 25.0, "CAD aTDC"),
            soi_max=float_param(self, "soi_max", 5.0, "latest SOI the controller commands",
                                -45.0, 25.0, "CAD aTDC"),
            resolution=float_param(self, "soi_resolution", 0.1,
                                   "SOI command resolution (0 = none)", 0.0, 1.0, "CAD"))
        self.drive = bool_param(self, "drive_injector", True, "publish on /engine/soi_cmd; "
                                "false = shadow mode, only /control/<name>/soi")
        soi_initial = float_param(self, "soi_initial", -5.0, "SOI sent while the engine is "
                                  "motored and before the first computed command",
                                  -45.0, 25.0, "CAD aTDC")
        self.geometry = load_engine(str_param(
            self, "engine", DEFAULT_ENGINE, "engine description file whose nominal geometry "
            "the control law's model uses: a name in config/engines/ or a path")).geometry
        self.step = self.make_step(coeffs, actuator, soi_initial)
        egr_estimate = str_param(self, "egr_estimate", "this_cycle", "which EGR estimate "
                                 "cycle k uses: this_cycle (from cycle k's O2 readings, the "
                                 "paper's) or previous_cycle (cycle k-1's, as an ECU's "
                                 "continuously updated estimate; cycle 0: egr_initial); the "
                                 "case key egr_estimate", ("this_cycle", "previous_cycle"))
        egr_initial = float_param(self, "egr_initial", 0.0, "egr_estimate previous_cycle: the "
                                  "EGR estimate of cycle 0 (the egr_estimator's egr_initial)",
                                  0.0, 0.9)
        if egr_estimate == "previous_cycle":
            use_previous_egr(self.step, egr_initial)
        limits = declare_limits(self)
        self.pub_limit = None
        limit_source = str_param(self, "limit_source", "sensor", "where the limit supervisor "
                                 "reads the measured limit quantities: sensor (the plant's "
                                 "engine/p_max, dp_max, ringing_intensity: the in-cylinder "
                                 "sensor) or analyzer (engine/combustion/*)",
                                 ("sensor", "analyzer"))
        if bool_param(self, "limit_supervisor", False, "bound the reference by the engine's "
                      "limits (limits.*) from the measured engine/p_max, dp_max, "
                      "ringing_intensity and CA50: fast retard, slow advance and a predictive "
                      "bound; the driving controller "
                      "publishes the bound on control/ca50_limit"):
            supervise(self.step, limits)
            if self.drive:
                self.pub_limit = self.create_publisher(Float64, topics.CA50_LIMIT, CYCLE_PUB_QOS)
        self.pub_soi = self.create_publisher(Float64, self.controller.topic(), CYCLE_PUB_QOS)
        self.pub_traces = [(t, self.create_publisher(Float64, self.controller.topic(t.name),
                                                     CYCLE_PUB_QOS))
                           for t in self.controller.traces]
        self.pub_cmd = (self.create_publisher(Float64, topics.SOI_CMD, CYCLE_PUB_QOS)
                        if self.drive else None)
        names, lags = self.step.inputs()
        self.input_topics = {n: (topics.COMBUSTION[n] if limit_source == "analyzer"
                                 and n in topics.LIMIT_TOPICS else topics.signal_topic(n))
                             for n in names}
        self.cycles = CycleAssembler(list(self.input_topics.values()),
                                     {self.input_topics[n]: lag for n, lag in lags.items()})
        # inputs and outputs as serialised std_msgs/Float64 (raw subscriptions, float_bytes):
        # the same bytes on the wire, no message object per value
        self.subs = [CycleSubscription(self, Float64, t,
                                       lambda m, t=t: self._on(t, float_value(m)), raw=True)
                     for t in self.input_topics.values()]
        self._names = tuple(self.input_topics.items())
        self.health = Health(self)
        self.health.set("ok", f"waiting for {', '.join(s.topic_name for s in self.subs)}",
                        mode="driving injector" if self.drive else "shadow")

    def describe(self) -> registry.Controller:
        """Return the descriptor of the controller this node runs (:attr:`CONTROLLER`)."""
        return registry.get(self.CONTROLLER)

    def make_step(self, coeffs, actuator, soi_initial):
        """Build the controller's step, its tuning parameters declared from the descriptor."""
        values = {p.name: declare_parameter(self, p) for p in self.controller.parameters}
        if self.controller.takes("geometry"):  # the engine file's nominal geometry
            values["geometry"] = self.geometry
        return self.controller.make_step(coeffs, actuator, soi_initial, **values)

    def _on(self, topic, value):
        for k, values in self.cycles.add(topic, value):
            soi, level, message = self.step.step(k, {name: values[t] for name, t in self._names})
            command = float_bytes(soi)
            if self.pub_cmd is not None:  # the injector's command first: it is on the SOI path
                self.pub_cmd.publish(command)
            traces = [trace.value(self.step) for trace, _ in self.pub_traces]
            limit = self.step.limit_supervisor.limit if self.pub_limit is not None else None
            if self.pub_cmd is not None:
                # what no SOI of this cycle needs: after the plant's booking (AfterSoi)
                AfterSoi.run(lambda k=k, command=command, soi=soi, traces=traces, limit=limit,
                             level=level, message=message:
                             self._publish_rest(k, command, soi, traces, limit, level, message))
            else:
                self._publish_rest(k, command, soi, traces, limit, level, message)

    def _publish_rest(self, k: int, command: bytes, soi: float, traces: list, limit,
                      level: str, message: str) -> None:
        """Publish cycle ``k``'s SOI topic, traces, limit bound and health; collect garbage.

        The trace values and the bound were taken from the step when it ran.
        """
        self.pub_soi.publish(command)
        for (_, pub), value in zip(self.pub_traces, traces):
            pub.publish(float_bytes(value))
        if limit is not None:
            self.pub_limit.publish(float_bytes(limit))
        self.health.set(level, message, cycle=k, soi=f"{soi:.1f}")
        CycleGc.between_cycles(self)
