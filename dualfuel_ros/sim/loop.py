"""The closed loop of a case without DDS: the graph's per-cycle work in one plain Python loop.

Each cycle does what the nodes do, with the same code (``plant_settings.PlantSettings``,
``engine.plant.MultiCylinderEngine``,
``engine.commands.PlantCommands``, ``Case.demand_at``, ``control.steps``), in the order the
lockstep graph does it: the test bench's demand and reference at the cycle's /clock time, the
plant's IVC report, the EGR estimate (with ``egr_estimate: previous_cycle`` the controllers read
the previous cycle's), every controller of the run (the driving one and, with
``shadow``, the others) in the order their inputs allow, then the closed cycle with the driving
controller's SOI. For the same case and controller it gives the CA50 and SOI traces of
``dualfuel run`` bit for bit (test/test_loop.py), without the cost of the graph's messages
(``dualfuel bench`` compares the two); sweeps use it.

Beyond what a case file can say, a scenario may add errors the plant does not model as sensors
(``signal_errors``: bias and relative scale on the controllers' phi_di, phi_ng and EGR-estimate
inputs), a controller model other than the case's calibration (``coeffs``) and settings of
a controller that are node parameters in the graph (``step_options``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from dualfuel_ros.cases import Case
from dualfuel_ros.control import registry
from dualfuel_ros.control.analyzer import ESTIMATES, AnalyzerStep
from dualfuel_ros.control.characteristics import (
    CHARACTERISTICS,
    CalibrationEvent,
    CalibrationState,
    validate,
)
from dualfuel_ros.control.steps import ControllerStep, EgrStep, supervise, use_previous_egr
from dualfuel_ros.engine.commands import PlantCommands
from dualfuel_ros.engine.description import load_engine
from dualfuel_ros.model.coefficients import CALIBRATION_FILES, ModelCoefficients, load_coefficients
from dualfuel_ros.plant_settings import PlantSettings
from dualfuel_ros.resources import config_path
from dualfuel_ros.simtime import as_clocked

SIGNAL_ERROR_TARGETS = ("phi_di", "phi_ng", "egr")
"""Controller inputs a scenario may corrupt with ``signal_errors`` (``egr`` is the estimate)."""

WIDE_SIGNALS = ("speed", "phi_ng", "phi_di")
"""The plant's engine-wide IVC report that the controllers read."""

CYLINDER_SIGNALS = ("p_ivc", "t_ivc")
"""The plant's per-cylinder IVC report that the controllers read."""

PLANT_SIGNALS = WIDE_SIGNALS + CYLINDER_SIGNALS

LAGGED = {"ca50": "ca50_measured", "soi_applied": "soi", "p_max": "p_max", "dp_max": "dp_max",
          "ringing_intensity": "ringing_intensity"}
"""Signals the controllers read from the previous cycle: signal -> field of CycleOutputs.

With ``ca50_source: analyzer`` the limit quantities (:data:`LIMIT_SIGNALS`) come from the
analyzer's result instead, as the graph's controllers then read ``engine/combustion/*``
(``limit_source: analyzer``, ros.graph)."""

RESULT_TRACES = (("ca50", "ca50"), ("ca50_measured", "ca50_measured"), ("soi_applied", "soi"),
                 ("soc", "soc"), ("imep", "imep"), ("p_max", "p_max"), ("dp_max", "dp_max"),
                 ("ringing_intensity", "ringing_intensity"))
"""Per-cylinder traces of a closed cycle: trace key -> field of CycleOutputs."""

LIMIT_SIGNALS = ("p_max", "dp_max", "ringing_intensity")
"""The limit supervisor's inputs (engine.limits.LIMIT_NAMES)."""


def run_controllers(case: Case, controller: str) -> list[str]:
    """List the controllers of one run (the graph's controller nodes too).

    ``controller`` drives; with ``case.shadow`` the case's other controllers follow in shadow
    mode, with those the driving one needs beside it (its registry ``needs``: the feedforward
    controller joins the adaptive one, its fallback when the CA50 feedback is lost), in
    registry order.
    """
    if not case.shadow:
        return [controller]
    shadow = set(case.controllers) | set(registry.get(controller).needs)
    return [controller] + [c for c in registry.names() if c in shadow and c != controller]


def case_coefficients(case: Case, names) -> dict[str, ModelCoefficients]:
    """Return each controller's CA50 model: the file of its calibration in ``case``."""
    files = {n: CALIBRATION_FILES[case.calibration_of(n)] for n in names}
    loaded = {f: load_coefficients(config_path("params", f)) for f in set(files.values())}
    return {n: loaded[f] for n, f in files.items()}


def order_steps(steps: dict, outputs: dict | None = None) -> list[tuple[str, ControllerStep]]:
    """Order the controllers so that each one's same-cycle inputs are computed before it.

    ``outputs`` maps a controller to the signal of its SOI (default: its step's ``OUTPUT``).
    """
    outputs = outputs or {n: s.OUTPUT for n, s in steps.items()}
    known = {"ca50_ref", "egr", *PLANT_SIGNALS}
    todo, done = dict(steps), []
    while todo:
        ready = [n for n, s in todo.items()
                 if all(i in known or i in s.inputs()[1] for i in s.inputs()[0])]
        if not ready:
            raise ValueError(f"controllers {sorted(todo)} wait for each other's SOI in the "
                             "same cycle")
        for n in ready:
            done.append((n, todo.pop(n)))
            known.add(outputs[n])
    return done


def make_steps(names: list[str], coeffs, options: dict | None = None) -> dict:
    """Build the registered step of each controller, as ``dualfuel run`` configures its node.

    Each descriptor knows that configuration (``Controller.keywords``): e.g. the adaptive
    controller falls back to the feedforward one when that one runs. ``coeffs`` is one
    ModelCoefficients for every controller or a mapping controller -> ModelCoefficients;
    ``options`` maps a controller to keyword arguments of its step.
    """
    options = options or {}
    per = coeffs if isinstance(coeffs, dict) else {n: coeffs for n in names}
    out = {}
    for n in names:
        c = registry.get(n)
        out[n] = c.make_step(per[n], **{**c.keywords(names), **options.get(n, {})})
    return out


@dataclass
class SignalError:
    """An error on a controller input: measured = true * (1 + scale) + bias."""

    bias: float = 0.0
    scale: float = 0.0

    def apply(self, value: float) -> float:
        """Return the corrupted value (NaN stays NaN)."""
        return value * (1.0 + self.scale) + self.bias


WIDE_TRACES = ("time", "ca50_ref", "speed", "phi_ng", "phi_di", "egr", "egr_estimate")
"""Engine-wide per-cycle traces."""

PLANT_TRACES = ("ca50", "ca50_measured", "soi", "soi_applied", "p_ivc", "t_ivc", "x_r", "soc",
                "imep", "p_max", "dp_max", "ringing_intensity", "ca50_limit")
"""Per-cylinder per-cycle traces of the plant (``soi``: the driving controller's command) and
the limit supervisor's bound ``ca50_limit`` (NaN without one)."""


def cylinder_trace_keys() -> tuple:
    """Return the per-cylinder per-cycle traces: the plant's and each registered controller's.

    Those of a controller are ``soi_<name>`` and its descriptor's trace keys (NaN when it does
    not run).
    """
    ctrl = registry.all_trace_topics()
    outputs = tuple(k for k in ctrl if k.startswith("soi_"))
    return (*PLANT_TRACES[:4], *outputs, *PLANT_TRACES[4:],
            *(k for k in ctrl if not k.startswith("soi_")))


ANALYSED = ("ca10", "ca50", "ca90", "imep", "p_max", "theta_p_max", "dp_max",
            "ringing_intensity")
"""Results of the combustion analyzer, traced as ``analysed_<name>``."""

ANALYZER_TRACES = tuple(f"analysed_{n}" for n in ANALYSED) + ESTIMATES
"""Per-cylinder traces of the combustion analyzer (runs with ``ca50_source: analyzer``)."""


def trace_keys() -> tuple:
    """Per-cycle traces of a loop run: the keys of ``ros.run.traces_from_bag``.

    With :data:`ANALYZER_TRACES` too when the case's CA50 comes from the analyzer.
    """
    return WIDE_TRACES + cylinder_trace_keys()


@dataclass
class LoopRun:
    """Per-cycle arrays of one run (index k = cycle k) and the count of controller warnings.

    ``traces`` is laid out as ``ros.run.traces_from_bag`` lays out a bag: every key
    at the top level for one cylinder; with N > 1 the per-cylinder ones in
    ``traces["cylinders"][c]`` (c = 1 ... N) and ``traces["ca50_spread"]``.
    """

    controller: str
    traces: dict = field(default_factory=dict)
    warnings: int = 0


def run_loop(case: Case, controller: str, coeffs=None, signal_errors: dict | None = None,
             step_options: dict | None = None, calibration=(),
             analyzer_options: dict | None = None) -> LoopRun:
    """Run ``case`` with ``controller`` driving the injectors, without ROS.

    Parameters
    ----------
    case : Case
        The schedule, plant settings, cylinders and faults (as for ``dualfuel run``).
    controller : str
        The driving controller (a registered name, ``control.registry.names()``).
    coeffs : ModelCoefficients or dict, optional
        The controllers' CA50 model, for all of them or per controller name; default the file
        of each controller's calibration in the case (:func:`case_coefficients`), as the graph.
    signal_errors : dict, optional
        ``{signal: SignalError}`` for signals of :data:`SIGNAL_ERROR_TARGETS`.
    step_options : dict, optional
        ``{controller: {keyword: value}}`` for its step class (what are node parameters in the
        graph, e.g. ``{"combined": {"settings": FilterSettings(drift_sd=0.05)}}``).
    calibration : sequence of (float, str, float), optional
        Calibration writes ``(time_s, name, value)``, as the ``ecu/calibration`` events of the
        graph: each is checked at once (ValueError if refused) and effective from the first
        cycle whose /clock time is at or after ``time_s`` (``CA50_ref_offset`` is added to the
        case's reference, as the test bench does).
    analyzer_options : dict, optional
        Keyword arguments of every cylinder's ``control.analyzer.AnalyzerStep`` (the
        combustion_analyzer node's parameters) when the case has ``ca50_source: analyzer``.

    Returns
    -------
    LoopRun with the traces of :func:`trace_keys` (NaN where a signal does not exist, e.g.
    ``alpha`` without the adaptive controller).
    """
    errors = dict(signal_errors or {})
    unknown = set(errors) - set(SIGNAL_ERROR_TARGETS)
    if unknown:
        raise ValueError(f"signal_errors on {sorted(unknown)}: allowed {SIGNAL_ERROR_TARGETS}")
    writes = sorted(((float(t), CalibrationEvent(n, validate(n, v), "loop"))
                     for t, n, v in calibration), key=lambda w: w[0])
    bench = CalibrationState([n for n, c in CHARACTERISTICS.items() if c.owner == "test_bench"])
    engine = PlantSettings.from_case(case).build()  # what the plant node builds
    commands = PlantCommands(engine.soi)
    egr_step = EgrStep()
    names = run_controllers(case, controller)
    coeffs = coeffs or case_coefficients(case, names)
    cylinders = range(1, case.cylinders + 1)
    descriptors = registry.controllers()
    outputs = {d.name: d.output for d in descriptors}
    nominal = load_engine(case.engine).geometry  # what the ECU knows of the engine
    step_options = {n: ({"geometry": nominal} if registry.get(n).takes("geometry") else {})
                    | (step_options or {}).get(n, {}) for n in names}
    steps = {c: order_steps(make_steps(names, coeffs, step_options), outputs)  # a node set each
             for c in cylinders}
    if case.limits is not None:   # the shared limit supervisor bounds every controller's reference
        for c in cylinders:
            for _, step in steps[c]:
                supervise(step, case.limits)
    previous_egr = case.egr_estimate == "previous_cycle"
    if previous_egr:   # cycle k reads cycle k-1's estimate; cycle 0 the estimator's initial one
        for c in cylinders:
            for _, step in steps[c]:
                use_previous_egr(step, egr_step.estimator.estimate)
    egr_last = None    # previous_cycle: the estimate of the cycle before (None in cycle 0)
    # ca50_source: analyzer: one combustion analyzer per cylinder, as the graph's nodes, knowing
    # the engine file's nominal geometry
    options = {"geometry": engine.geometry, **(analyzer_options or {})}
    analyzers = {c: AnalyzerStep(**options) for c in cylinders} \
        if case.ca50_source == "analyzer" else {}
    wide = {k: [] for k in WIDE_TRACES}
    per = {c: {k: [] for k in cylinder_trace_keys() + (ANALYZER_TRACES if analyzers else ())}
           for c in cylinders}
    last = {c: None for c in cylinders}
    analysed_limits = {c: None for c in cylinders}   # the analyzer's, with ca50_source analyzer
    warnings = 0
    # each cylinder's per-cycle work and rows, looked up once (the steps' inputs are fixed once
    # configured, as a node reads them once): (name, step, signals it reads, its output)
    plans = {c: [(name, step, step.inputs()[0], outputs[name]) for name, step in steps[c]]
             for c in cylinders}
    output_rows = {c: [(per[c][d.output], d.output) for d in descriptors] for c in cylinders}
    trace_rows = {c: [(per[c][d.trace_key(trace)], trace, dict(steps[c]).get(d.name))
                      for d in descriptors for trace in d.traces] for c in cylinders}
    limit_of = {c: getattr(dict(steps[c])[controller], "limit_supervisor", None)
                for c in cylinders}   # a step of the protocol alone has none
    ivc_rows = {c: [(per[c][key], key) for key in ("p_ivc", "t_ivc", "x_r")] for c in cylinders}
    result_rows = {c: [(per[c][key], attr) for key, attr in RESULT_TRACES] for c in cylinders}
    lagged = tuple(LAGGED.items())
    while True:
        k = engine.index
        t = as_clocked(engine.time)
        demand, _ = commands.demand(case.demand_at(t), engine.demand, k)
        w = engine.start_cycle(demand)
        while writes and writes[0][0] <= t + 1e-12:
            bench.submit(writes.pop(0)[1])
        bench.apply()
        signals = {"ca50_ref": case.value("ca50_ref", t) + bench["CA50_ref_offset"]}
        for name in WIDE_SIGNALS:
            signals[name] = float(getattr(w, name))
        egr_estimate, _, _ = egr_step.step(k, w.o2_ambient, w.o2_intake, w.o2_exhaust)
        signals["egr"] = egr_last if previous_egr else egr_estimate
        egr_last = egr_estimate
        for name, value in (("time", t), ("ca50_ref", signals["ca50_ref"]), ("speed", w.speed),
                            ("phi_ng", w.phi_ng), ("phi_di", w.phi_di), ("egr", w.egr),
                            ("egr_estimate", egr_estimate)):
            wide[name].append(float(value))
        for name, err in errors.items():
            if signals[name] is not None:   # previous_cycle's cycle 0: its initial value as is
                signals[name] = err.apply(signals[name])
        soi_now = {}
        for c in cylinders:
            i = w.cylinders[c - 1]
            sig = dict(signals, p_ivc=float(i.p_ivc), t_ivc=float(i.t_ivc))
            before = last[c]
            for name, attr in lagged:
                sig[name] = None if before is None else float(getattr(before, attr))
            if analyzers:
                sig.update(analysed_limits[c] or dict.fromkeys(LIMIT_SIGNALS))
            for name, step, needed, output in plans[c]:
                soi, level, _ = step.step(k, {n: sig[n] for n in needed})
                warnings += level != "ok"
                sig[output] = soi
                if name == controller:
                    soi_now[c] = soi
            row = per[c]
            row["soi"].append(soi_now[c])
            for values, output in output_rows[c]:
                values.append(float(sig.get(output, math.nan)))
            for values, trace, owner in trace_rows[c]:
                values.append(trace.value(owner) if owner is not None else math.nan)
            for values, key in ivc_rows[c]:
                values.append(float(getattr(i, key)))
            sup = limit_of[c]
            row["ca50_limit"].append(sup.limit if sup is not None else math.nan)
        for c in engine.order:
            soi, _ = commands.soi(c, soi_now[c])
            out = engine.finish_cylinder(c, soi)
            commands.applied(c, out.soi)
            row = per[c]
            if analyzers:
                i = w.cylinders[c - 1]
                a = analyzers[c].step(k, engine.cylinders[c].pressure_sensor.label,
                                      out.pressure_measured, float(i.p_ivc), float(i.t_ivc),
                                      float(w.speed), float(w.phi_di), float(w.phi_ng))
                out = replace(out, ca50_measured=a.ca50)
                r = a.result
                for name in ANALYSED:
                    row[f"analysed_{name}"].append(float(getattr(r, name)) if r is not None
                                                   else math.nan)
                analysed_limits[c] = {n: row[f"analysed_{n}"][-1] for n in LIMIT_SIGNALS}
                for name, value in a.estimates.items():
                    row[name].append(float(value))
            last[c] = out
            for values, attr in result_rows[c]:
                values.append(float(getattr(out, attr)))
        if engine.time >= case.duration - 1e-9:
            break
    traces = {k: np.array(v) for k, v in wide.items()}
    arrays = {c: {k: np.array(v) for k, v in per[c].items()} for c in cylinders}
    if case.cylinders == 1:
        traces.update(arrays[1])
    else:
        traces["cylinders"] = arrays
        ca50 = np.array([a["ca50"] for a in arrays.values()])
        traces["ca50_spread"] = ca50.max(axis=0) - ca50.min(axis=0)
    return LoopRun(controller, traces, warnings)
