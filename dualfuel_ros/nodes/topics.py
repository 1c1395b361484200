"""Topic names of the graph, relative to the node's namespace, and the test bench's demand topics.

Inside the nodes every name is relative ("engine/ca50"), so that in the default namespace the
names are the contract's (``/engine/ca50``) and ``--ros-args -r __ns:=/rig2`` or a remapping
(``-r engine/speed:=/engine/speed``) places a node, or a whole graph, elsewhere. Two names stay
absolute, as ROS convention expects: ``/clock`` (rclpy's time source subscribes to the absolute
``/clock`` whatever the node's namespace; a relative "clock" would resolve to ``/<ns>/clock``,
which ``use_sim_time`` never reads) and ``/diagnostics`` (one aggregated topic per ROS graph).
The contract, with types and units, is docs/topics.md.
A namespaced graph of ``dualfuel run --namespace X`` remaps ``/clock`` to ``/X/clock`` (see
:func:`resolve`), so that two simulated clocks in one domain do not mix.
"""

CLOCK = "/clock"
SPEED = "engine/speed"
PHI_NG = "engine/phi_ng"
PHI_DI = "engine/phi_di"
P_IVC = "engine/p_ivc"
T_IVC = "engine/t_ivc"
O2_AMBIENT = "engine/o2/ambient"
O2_INTAKE = "engine/o2/intake"
O2_EXHAUST = "engine/o2/exhaust"
EGR_ESTIMATE = "engine/egr_estimate"
CA50_MEASURED = "engine/ca50_measured"
CA50 = "engine/ca50"
SOC = "engine/soc"
EGR = "engine/egr"
X_R = "engine/x_r"
IMEP = "engine/imep"
CYLINDER_PRESSURE = "engine/cylinder_pressure"
# the trace as the pressure sensor and crank encoder deliver it
CYLINDER_PRESSURE_MEASURED = "engine/cylinder_pressure_measured"
# the combustion analyzer's results (Float64 per cycle; the burned fraction is a Float64MultiArray)
COMBUSTION = {name: f"engine/combustion/{name}"
              for name in ("ca10", "ca50", "ca90", "imep", "p_max", "theta_p_max", "dp_max",
                           "ringing_intensity")}
BURNED_FRACTION = "engine/combustion/burned_fraction"
# the analyzer's per-cylinder estimates from the compression curve (Float64 per cycle)
ANALYZER_ESTIMATES = {name: f"engine/combustion/{name}"
                      for name in ("compression_ratio_estimate", "tdc_offset_estimate",
                                   "heat_loss_scale", "gamma_offset", "polytropic_index",
                                   "peg_offset")}
CA50_REF = "control/ca50_ref"
# the true trace's limit quantities (engine.limits): bar, bar/CAD, MW/m^2 (Eng 2002)
P_MAX = "engine/p_max"
DP_MAX = "engine/dp_max"
RINGING_INTENSITY = "engine/ringing_intensity"
LIMIT_TOPICS = {"p_max": P_MAX, "dp_max": DP_MAX, "ringing_intensity": RINGING_INTENSITY}
# the earliest CA50 the limit supervisor allows this cycle, CAD aTDC (NaN: no bound)
CA50_LIMIT = "control/ca50_limit"


def controller_topic(name: str, suffix: str = "soi") -> str:
    """Return the topic of controller ``name``'s SOI (or of its trace ``suffix``).

    Every registered controller publishes under ``control/<name>/``
    (``dualfuel_ros.control.registry``).

    >>> controller_topic("my_law"), controller_topic("adaptive", "alpha")
    ('control/my_law/soi', 'control/adaptive/alpha')
    """
    return f"control/{name}/{suffix}"


# the built-in controllers' topics, by name (docs/topics.md)
ADAPTIVE_SOI = controller_topic("adaptive")
FEEDFORWARD_SOI = controller_topic("feedforward")
COMBINED_SOI = controller_topic("combined")
COMBINED_OFFSET = controller_topic("combined", "offset")  # model error d^, CAD (engine - model)
ADAPTIVE_ALPHA = controller_topic("adaptive", "alpha")
ADAPTIVE_BETA = controller_topic("adaptive", "beta")
SOI_CMD = "engine/soi_cmd"
SOI_APPLIED = "engine/soi_applied"  # the SOI the injector used (after limits, resolution, faults)
DIAGNOSTICS = "/diagnostics"
# calibration events: std_msgs/String JSON {"name", "value", "source"} (control/characteristics.py)
CALIBRATION = "ecu/calibration"

# the test bench's operating-point demands to the plant (one message per cycle each)
DEMAND = {
    "speed": "bench/demand/speed",        # rpm
    "p_im": "bench/demand/p_im",          # intake-manifold pressure, bar absolute
    "t_im": "bench/demand/t_im",          # intake-manifold temperature, K
    "phi_di": "bench/demand/phi_di",
    "phi_ng": "bench/demand/phi_ng",
    "egr": "bench/demand/egr",            # EGR valve command, mass fraction
}

SIGNALS = {
    "ca50_ref": CA50_REF, "speed": SPEED, "phi_ng": PHI_NG, "phi_di": PHI_DI, "p_ivc": P_IVC,
    "t_ivc": T_IVC, "egr": EGR_ESTIMATE, "ca50": CA50_MEASURED, "soi_applied": SOI_APPLIED,
    "p_max": P_MAX, "dp_max": DP_MAX, "ringing_intensity": RINGING_INTENSITY,
}
"""The topic of each plant and bench signal a controller step (dualfuel_ros.control.steps)
reads; ``soi_<name>``, the SOI of controller ``<name>``, is on :func:`controller_topic`."""


def signal_topic(signal: str) -> str:
    """Return the topic of a controller step's input ``signal`` (KeyError if there is none).

    >>> signal_topic("ca50"), signal_topic("soi_feedforward")
    ('engine/ca50_measured', 'control/feedforward/soi')
    """
    if signal in SIGNALS:
        return SIGNALS[signal]
    if signal.startswith("soi_") and len(signal) > 4:
        return controller_topic(signal[4:])
    raise KeyError(f"{signal!r} is no controller input; known: {', '.join(SIGNALS)}, soi_<name>")


def controller_topics(names=None) -> tuple:
    """Return every topic of the registered controllers ``names`` (default: all), SOI first."""
    from dualfuel_ros.control import registry
    return tuple(t for c in registry.controllers(names) for t in c.trace_topics().values())


def is_controller_topic(topic: str) -> bool:
    """Return whether ``topic`` is a registered controller's (``control/<name>/<x>``)."""
    from dualfuel_ros.control import registry
    parts = topic.split("/")
    return len(parts) == 3 and parts[0] == "control" and parts[1] in registry.names()


PLANT_CYCLE_INPUTS = (SPEED, PHI_NG, PHI_DI, P_IVC, T_IVC, O2_AMBIENT, O2_INTAKE, O2_EXHAUST, EGR,
                      X_R)
"""Published by the plant at IVC of each cycle, before it needs the SOI."""

PLANT_CYCLE_OUTPUTS = (CA50, CA50_MEASURED, SOC, IMEP, SOI_APPLIED, CYLINDER_PRESSURE,
                       CYLINDER_PRESSURE_MEASURED, P_MAX, DP_MAX, RINGING_INTENSITY)
"""Published by the plant when the cycle is finished (CA50_MEASURED by the combustion analyzer
instead when it is the CA50 source)."""

ANALYZER_OUTPUTS = (*COMBUSTION.values(), *ANALYZER_ESTIMATES.values(), BURNED_FRACTION)
"""Published by the combustion analyzer for every cycle (NaN / empty where not defined)."""

def _builtin():
    from dualfuel_ros.control import registry
    return registry.builtin_names()


PER_CYCLE = (CLOCK, *DEMAND.values(), CA50_REF, *PLANT_CYCLE_INPUTS, EGR_ESTIMATE, ADAPTIVE_SOI,
             ADAPTIVE_ALPHA, ADAPTIVE_BETA, FEEDFORWARD_SOI, SOI_CMD, *PLANT_CYCLE_OUTPUTS)
"""Every topic that carries exactly one message per engine cycle in every run."""

CYCLE_TOPICS = (*PER_CYCLE, *(t for t in controller_topics(_builtin()) if t not in PER_CYCLE),
                *ANALYZER_OUTPUTS, CA50_LIMIT)
"""Every topic that carries one message per cycle in the runs whose graph publishes it (of the
built-in controllers; a plug-in's are :func:`controller_topics`)."""

TYPES = {t: "std_msgs/msg/Float64" for t in CYCLE_TOPICS}
TYPES.update({t: "std_msgs/msg/Float64"
              for t in (*COMBUSTION.values(), *ANALYZER_ESTIMATES.values())})
TYPES.update({CLOCK: "rosgraph_msgs/msg/Clock",
              CYLINDER_PRESSURE: "std_msgs/msg/Float64MultiArray",
              CYLINDER_PRESSURE_MEASURED: "std_msgs/msg/Float64MultiArray",
              BURNED_FRACTION: "std_msgs/msg/Float64MultiArray",
              DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
              CALIBRATION: "std_msgs/msg/String"})
"""Message type of every topic of the graph."""


def resolve(topic: str, namespace: str = "") -> str:
    """Return the absolute name a node in ``namespace`` uses for ``topic`` in a graph.

    The graph is that of ``dualfuel run``.

    Relative names are expanded as rcl expands them; ``/clock`` is remapped to ``/<ns>/clock``
    in a namespaced graph (:data:`CLOCK`), other absolute names are unchanged.

    >>> (resolve(CA50), resolve(CA50, "rig2"), resolve(CLOCK, "/rig2"),
    ...  resolve(DIAGNOSTICS, "rig2"))
    ('/engine/ca50', '/rig2/engine/ca50', '/rig2/clock', '/diagnostics')
    """
    ns = namespace.strip("/")
    if topic == CLOCK:
        return f"/{ns}/clock" if ns else CLOCK
    if topic.startswith("/"):
        return topic
    return f"/{ns}/{topic}" if ns else f"/{topic}"


PER_CYLINDER = (P_IVC, T_IVC, X_R, CA50, CA50_MEASURED, SOC, IMEP, SOI_APPLIED, CYLINDER_PRESSURE,
                CYLINDER_PRESSURE_MEASURED, P_MAX, DP_MAX, RINGING_INTENSITY, CA50_LIMIT, SOI_CMD,
                *ANALYZER_OUTPUTS)
"""Topics of which an N-cylinder graph has one per cylinder, under ``cyl<i>/``: the plant's
per-cylinder signals and the combustion analyzer's results (one analyzer node per cylinder);
every controller's topics too (one controller node per cylinder): :func:`is_per_cylinder`."""


def is_per_cylinder(topic: str) -> bool:
    """Return whether an N-cylinder graph has ``topic`` once per cylinder (under ``cyl<i>/``)."""
    return topic in PER_CYLINDER or is_controller_topic(topic)


ENGINE_WIDE_INPUTS = (CA50_REF, SPEED, PHI_NG, PHI_DI, EGR_ESTIMATE, CALIBRATION)
"""Controller and analyzer inputs that stay at the root in an N-cylinder graph (a cylinder's
controller or analyzer, started in namespace /cyl<i>, has them remapped there)."""


def in_cylinder(name: str, cylinder: int, cylinders: int) -> str:
    """Return the name of per-cylinder topic ``name`` for ``cylinder`` of ``cylinders``.

    ``name`` itself for one cylinder, else under ``cyl<i>/``, relative to the node's namespace
    like every name here.

    >>> in_cylinder(CA50, 2, 6), in_cylinder(CA50, 1, 1)
    ('cyl2/engine/ca50', 'engine/ca50')
    """
    if cylinders == 1:
        return name
    if name.startswith("/"):
        raise ValueError(f"{name}: an absolute name has no per-cylinder form")
    return f"cyl{cylinder}/{name}"


def graph_types(cylinders: int = 1, controllers=None) -> dict:
    """Return the message type of every topic of an N-cylinder graph (:data:`TYPES` for N = 1).

    ``controllers``: names of registered controllers whose topics are added (a plug-in's).
    """
    out = {}
    types = dict(TYPES)
    types.update({t: "std_msgs/msg/Float64" for t in controller_topics(controllers or ())})
    for name, msgtype in types.items():
        if is_per_cylinder(name):
            for c in range(1, cylinders + 1):
                out[in_cylinder(name, c, cylinders)] = msgtype
        else:
            out[name] = msgtype
    return out
