"""combustion_analyzer: CA10/50/90, IMEP and pressure peaks from the measured pressure trace.

Each cycle it takes /engine/cylinder_pressure_measured (the sensor's trace on the encoder grid its
layout label names) with the cycle's /engine/p_ivc (the pegging reference), /engine/t_ivc and
/engine/speed, and /engine/phi_di, /engine/phi_ng (no fuel = a motored cycle). The motored cycles
give the encoder's TDC offset, the cylinder's compression ratio and the heat-loss multiplier;
every cycle is pegged by a polytropic fit, filtered and analysed (the per-cycle logic is
dualfuel_ros.control.analyzer.AnalyzerStep, which the loop without DDS calls too). One message
per cycle on each output:

- /engine/combustion/{ca10,ca50,ca90} (CAD aTDC), imep (bar), p_max (bar), theta_p_max
  (CAD aTDC), dp_max (bar/CAD), ringing_intensity (MW/m^2, Eng 2002): NaN where undefined
  (burn angles of a motored cycle, anything of an implausible trace);
- /engine/combustion/{compression_ratio_estimate, tdc_offset_estimate (CAD), heat_loss_scale,
  gamma_offset, polytropic_index, peg_offset (bar)}: the cylinder's estimates from its
  compression curve (the last two of this cycle's pegging fit, NaN when the cycle could not be
  analysed);
- /engine/combustion/burned_fraction (Float64MultiArray): the burned-fraction curve, its layout
  label naming its crank grid (true CAD aTDC after the TDC correction); empty when undefined;
- with ca50_source:=analyzer, /engine/ca50_measured: the analysed CA50, NaN for a cycle without
  a valid one, which the adaptive controller treats as lost feedback.

A fired cycle without a valid CA50 (misfire, flatline, saturation, implausible compression after
pegging, burned fraction not through 0.5 once) is reported as a WARN on /diagnostics.

The node analyses one cylinder. For an N-cylinder engine, ``dualfuel run`` starts one per cylinder
from this executable in namespace ``cyl<i>`` with the engine-wide inputs remapped to the root:

    ros2 run dualfuel_ros combustion_analyzer --ros-args -r __ns:=/cyl3 \
        -r engine/speed:=/engine/speed -r engine/phi_di:=/engine/phi_di \
        -r engine/phi_ng:=/engine/phi_ng -p ca50_source:=analyzer

    ros2 run dualfuel_ros combustion_analyzer --ros-args -p ca50_source:=analyzer
"""

from __future__ import annotations

import math

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from dualfuel_ros.control import combustion_analysis as ca
from dualfuel_ros.control.analyzer import AnalyzerStep
from dualfuel_ros.engine.description import DEFAULT_ENGINE, load_engine
from dualfuel_ros.engine.pressure_sensor import grid_label
from dualfuel_ros.nodes import topics
from dualfuel_ros.nodes.common import (
    CYCLE_PUB_QOS,
    CycleSubscription,
    Health,
    bool_param,
    float_param,
    int_param,
    run_node,
    str_param,
)
from dualfuel_ros.nodes.cycle_sync import CycleAssembler

INPUTS = {"trace": topics.CYLINDER_PRESSURE_MEASURED, "p_ivc": topics.P_IVC, "t_ivc": topics.T_IVC,
          "speed": topics.SPEED, "phi_di": topics.PHI_DI, "phi_ng": topics.PHI_NG}
CA50_SOURCES = ("sensor", "analyzer")


class CombustionAnalyzerNode(Node):
    """The heat-release analysis of every cycle as a node (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__("combustion_analyzer", **kwargs)
        method = str_param(self, "method", "gross", "heat release: gross (net + Hohenberg wall "
                           "heat with the motored-fitted multiplier and the calibrated "
                           "combustion term, gamma(T, lambda) with the burned gas's offset "
                           "fitted on the expansion), net "
                           "(gamma(T, lambda)), rassweiler_withrow or pressure_ratio "
                           "(Sellnau: p / p_motored - 1)", ca.METHODS)
        peg = str_param(self, "peg", "polytropic", "pegging: polytropic (least-squares fit of "
                        "p = K V^-n + offset to the compression) or manifold (the trace after "
                        "IVC referenced to /engine/p_ivc)", ca.PEG_METHODS)
        tdc_offset = float_param(self, "tdc_offset", 0.0, "encoder zero minus true TDC used "
                                 "until (or instead of) the estimate from motored cycles",
                                 -2.0, 2.0, "CAD")
        estimate_tdc = bool_param(self, "estimate_tdc", True, "estimate the TDC offset, "
                                  "compression ratio, heat-loss multiplier and gamma offset "
                                  "from the motored cycles, and the compression ratio from the "
                                  "fired cycles' compression too")
        tdc_cycles = int_param(self, "tdc_cycles", 2, "motored cycles of the first estimate (it "
                               "is made at the first fired cycle if fewer came)", 1, 100)
        full_scale = float_param(self, "full_scale", ca.FULL_SCALE, "transducer full "
                                 "scale: a trace reaching it is refused as saturated",
                                 50.0, 1000.0, "bar")
        self.ca50_source = str_param(self, "ca50_source", "sensor", "analyzer: also publish the "
                                     "analysed CA50 on /engine/ca50_measured (the plant must then "
                                     "not publish it)", CA50_SOURCES)
        engine = str_param(self, "engine", DEFAULT_ENGINE, "engine description file (a name in "
                           "config/engines/ or a path): the nominal geometry the analysis "
                           "knows")
        geometry = load_engine(engine).geometry  # a bad file: one line and exit 2 (run_node)
        self.analyzer = AnalyzerStep(method, peg, tdc_offset, estimate_tdc, tdc_cycles,
                                     full_scale, geometry)
        self.pub = {name: self.create_publisher(Float64, t, CYCLE_PUB_QOS)
                    for name, t in topics.COMBUSTION.items()}
        self.pub_est = {name: self.create_publisher(Float64, t, CYCLE_PUB_QOS)
                        for name, t in topics.ANALYZER_ESTIMATES.items()}
        self.pub_xb = self.create_publisher(Float64MultiArray, topics.BURNED_FRACTION,
                                            CYCLE_PUB_QOS)
        self.pub_ca50 = (self.create_publisher(Float64, topics.CA50_MEASURED, CYCLE_PUB_QOS)
                         if self.ca50_source == "analyzer" else None)
        self.cycles = CycleAssembler(list(INPUTS.values()))
        self.subs = [CycleSubscription(self, Float64, t, lambda m, t=t: self._on(t, m.data))
                     for k, t in INPUTS.items() if k != "trace"]
        self.subs.append(CycleSubscription(self, Float64MultiArray,
                                           topics.CYLINDER_PRESSURE_MEASURED, self._on_trace))
        self.invalid = 0
        # compile (or load from the disk cache) the analysis now, while the graph starts, not at
        # the first cycle; the subscriptions above queue what arrives meanwhile
        ca.warm_kernels()
        self.health = Health(self)
        self.health.set("ok", f"waiting for {topics.CYLINDER_PRESSURE_MEASURED}",
                        tdc_offset=f"{tdc_offset:.3f}")

    def _on_trace(self, msg: Float64MultiArray) -> None:
        label = msg.layout.dim[0].label if msg.layout.dim else ""
        self._on(topics.CYLINDER_PRESSURE_MEASURED, (label, np.asarray(msg.data, dtype=float)))

    def _on(self, topic, value) -> None:
        for k, v in self.cycles.add(topic, value):
            self._cycle(k, {name: v[t] for name, t in INPUTS.items()})

    def _cycle(self, k: int, x: dict) -> None:
        label, trace = x["trace"]
        out = self.analyzer.step(k, label, trace, x["p_ivc"], x["t_ivc"], x["speed"],
                                 x["phi_di"], x["phi_ng"])
        for level, text, values in out.events:
            if level == "ok":
                self.get_logger().info(text)
            self.health.set(level, text, **values)
        self._publish(k, out)

    def _publish(self, k: int, out) -> None:
        r, problem, fired = out.result, out.problem, out.fired
        nan = math.nan
        for name, pub in self.pub.items():
            pub.publish(Float64(data=float(getattr(r, name)) if r is not None else nan))
        for name, pub in self.pub_est.items():
            pub.publish(Float64(data=float(out.estimates.get(name, nan))))
        arr = Float64MultiArray()
        if r is not None and r.valid:
            arr.layout.dim = [MultiArrayDimension(label=grid_label(r.theta, "burned fraction"),
                                                  size=r.theta.size, stride=r.theta.size)]
            arr.data = r.burned_fraction.tolist()
        self.pub_xb.publish(arr)
        ca50 = out.ca50
        if self.pub_ca50 is not None:
            self.pub_ca50.publish(Float64(data=ca50))
        if problem and fired:
            self.invalid += 1
            self.health.set("warn", f"{problem}: no CA50", cycle=k, invalid_cycles=self.invalid)
        elif fired:
            if self.health.level == "warn" and self.health.message.endswith("no CA50"):
                self.health.set("ok", f"cycle {k}: CA50 {ca50:.2f} CAD aTDC", cycle=k)
            self.health.values.update(cycle=str(k), ca50=f"{ca50:.3f}")


def main(args=None):
    """Run the combustion_analyzer node (``ros2 run dualfuel_ros combustion_analyzer``)."""
    return run_node(CombustionAnalyzerNode, "combustion_analyzer", args)


if __name__ == "__main__":
    raise SystemExit(main())
