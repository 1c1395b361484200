"""Case files: the operating-point schedule of a run, checked on load.

A case file is YAML::

    name: case1
    description: Table A case 1, reference CA50 step 8 -> 10 CAD at 5 s
    duration: 10.0                 # s of simulated time
    seed: 0                        # plant noise / variability seed
    controllers: [adaptive, feedforward]   # one run each, a fresh plant per run
    shadow: true                   # the other controllers run in shadow mode
    calibration: operating         # optional: the controllers' model coefficients, one of
                                   # operating (default), table2, paper (config/params/*.yaml);
                                   # or per controller: {adaptive: table2, feedforward: table2}
                                   # (a controller not named gets the default)
    initial:                       # the first operating condition
      speed: 1200                  # rpm
      p_im_gauge: 2.0              # intake-manifold pressure, bar gauge (Table A)
      t_im: 300                    # intake-manifold temperature, K
      phi_di: 0.4                  # diesel equivalence ratio
      phi_ng: 0.4                  # natural-gas equivalence ratio
      egr: 0.25                    # EGR valve command, mass fraction
      ca50_ref: 8.0                # reference CA50, CAD aTDC
    changes:                       # zero or more, in time order
      - at: 5.0                    # s; the change starts after this instant
        ramp: 0.5                  # s; 0 = step
        set: {speed: 1500}
    plant:                         # optional plant settings
      motored_cycles: 2
      ignition_variability: 0.0    # SD of ln(ignition-delay multiplier)
      burn_variability: 0.0
      wall_heat_scale: 1.0         # multiplier on the wall heat transfer (0.5-2)
      sensors:                     # noise / bias / lag / resolution per sensor; a sensor
        default: realistic         # not named gets engine.sensors.DEFAULT_SENSORS (realistic,
                                   # the default) or a perfect one (ideal); ``sensors: ideal``
                                   # pins every sensor ideal (the paper's reproduction cases)
        ca50: {noise: 0.5}
        cylinder_pressure: {resolution: 0.2, tdc_error: 0.3, gain_error: 0.02, offset_max: 0.3,
                            offset_drift: 0.05, noise: 0.05, thermal_shock: 0.0, full_scale: 600}
    cylinders: 6                   # optional, 1-6 (default 1: the single cylinder of today)
    cylinder_variation:            # optional with cylinders >= 2: SD over the cylinders
      injector_timing: 0.5         # CAD, injector timing offset
      pilot_quantity: 4.0          # %, pilot quantity error
      compression_ratio: 0.15      # compression-ratio spread
      egr_maldistribution: 8.0     # %, relative
      ng_maldistribution: 4.0      # %, relative
      wall_temperature: 10.0       # K
      seed: 0                      # seed of the deviations (not of the noise)
    engine: table1                 # optional: an engine file, a name in config/engines/ or a
                                   # path (relative to the case file's folder); default table1
    ca50_source: sensor            # or analyzer: the combustion_analyzer node computes the
                                   # measured CA50 from /engine/cylinder_pressure_measured
    egr_estimate: this_cycle       # or previous_cycle: cycle k's controllers use the EGR
                                   # estimate of cycle k-1's O2 readings (cycle 0: 0.0)
    faults:                        # optional fault injection, in simulated time
      - {type: nan, sensor: ca50, start: 4.0, end: 6.0}      # also: inf, stuck, bias (+ value)
      - {type: soi_loss, start: 3.0, end: 3.5}               # commands do not reach the injector

Errors name the file, the key, the value and what is allowed (:class:`CaseError`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from dualfuel_ros.control import registry
from dualfuel_ros.engine.description import DEFAULT_ENGINE, EngineFileError, load_engine
from dualfuel_ros.engine.limits import check_limits
from dualfuel_ros.engine.multicylinder import MAX_CYLINDERS, VARIATION
from dualfuel_ros.engine.plant import (
    ATMOSPHERE,
    DEMAND_LIMITS,
    SENSOR_NAMES,
    WALL_HEAT_SCALE_RANGE,
)
from dualfuel_ros.engine.pressure_sensor import SENSOR_LIMITS as PRESSURE_SENSOR_LIMITS
from dualfuel_ros.model.coefficients import CALIBRATION_FILES, DEFAULT_CALIBRATION

CONTROLLERS = registry.builtin_names()
"""The package's own controllers (what a sweep's ``controllers: all`` means); a case may name
any registered one (:func:`dualfuel_ros.control.registry.names`, plug-ins included)."""
CA50_SOURCES = ("sensor", "analyzer")
"""Who measures CA50: the plant's CA50 sensor (noise/bias/lag on the true CA50) or the
combustion_analyzer node, from the pressure trace."""

EGR_ESTIMATES = ("this_cycle", "previous_cycle")
"""Which EGR estimate the controllers of cycle k use: the one Eqn 69 makes from cycle k's O2
readings (the default, the paper's), or the one from cycle k - 1's (cycle 0: the estimator's
initial value, 0.0), as an ECU uses its continuously updated estimate; the O2 sensors and the
estimator then run after the cycle's SOI commands are booked, off the IVC-to-SOI path."""

SIGNALS = {
    # name: (lo, hi, unit, meaning)
    "speed": (*DEMAND_LIMITS["speed"], "engine speed"),
    "p_im_gauge": (DEMAND_LIMITS["p_im"][0] - ATMOSPHERE, DEMAND_LIMITS["p_im"][1] - ATMOSPHERE,
                   "bar gauge", "intake-manifold pressure"),
    "t_im": (*DEMAND_LIMITS["t_im"], "intake-manifold temperature"),
    "phi_di": (*DEMAND_LIMITS["phi_di"], "diesel equivalence ratio"),
    "phi_ng": (*DEMAND_LIMITS["phi_ng"], "natural-gas equivalence ratio"),
    "egr": (*DEMAND_LIMITS["egr"], "EGR valve command"),
    "ca50_ref": (-10.0, 30.0, "CAD aTDC", "reference CA50"),
}
"""Scheduled signals with the plant's validity limits."""

TOP_KEYS = {"name", "description", "duration", "seed", "controllers", "shadow", "initial",
            "changes", "plant", "faults", "cylinders", "cylinder_variation", "ca50_source",
            "calibration", "engine", "limits", "egr_estimate"}
PLANT_KEYS = {"motored_cycles", "ignition_variability", "burn_variability", "wall_heat_scale",
              "sensors"}
SENSOR_KEYS_ORDER = ("noise", "bias", "lag", "resolution")
SENSOR_KEYS = set(SENSOR_KEYS_ORDER)
SENSOR_DEFAULTS = ("realistic", "ideal")
"""What ``plant.sensors`` gives a sensor it does not name: realistic production sensors
(``engine.sensors.DEFAULT_SENSORS``, the default) or ideal ones (``sensors: ideal``, as the
paper's reproduction cases pin)."""
CHANGE_KEYS = {"at", "ramp", "set"}
FAULT_KEYS = {"type", "sensor", "start", "end", "value"}
SENSOR_LIMITS = {"noise": (0.0, 1e3), "bias": (-1e3, 1e3), "lag": (0.0, 1e3),
                 "resolution": (0.0, 1e3)}
"""Ranges of a sensor's noise, bias, resolution (signal units) and lag (s): those the plant node
declares for its ``sensors.<sensor>.<key>`` parameters, so a case file the parser accepts also
starts."""
VARIATION_KEYS = {*VARIATION, "seed"}


class CaseError(ValueError):
    """A case file that cannot be run; the message names file, key, value and what is allowed."""


@dataclass(frozen=True)
class Change:
    """One entry of a case's ``changes``: from ``at`` (s), go to ``values`` over ``ramp`` (s)."""

    at: float
    ramp: float
    values: dict


@dataclass(frozen=True)
class Case:
    """A validated case file: what to run, for how long, and the schedule of its signals."""

    name: str
    description: str
    duration: float
    seed: int
    controllers: tuple
    shadow: bool
    initial: dict
    changes: tuple
    plant: dict = field(default_factory=dict)
    faults: tuple = ()
    path: str = ""
    cylinders: int = 1
    cylinder_variation: dict = field(default_factory=dict)
    ca50_source: str = "sensor"
    calibration: str | dict = ""
    engine: str = DEFAULT_ENGINE
    limits: dict | None = None
    """The engine's limits this case enforces (engine.limits; missing keys the engine file's):
    with them every controller's reference is bounded by the limit supervisor; None (no
    ``limits`` key): the limits are only watched."""
    egr_estimate: str = "this_cycle"
    """Which cycle's EGR estimate the controllers use (:data:`EGR_ESTIMATES`)."""

    def calibration_of(self, controller: str) -> str:
        """Return the name of ``controller``'s coefficient set.

        The case's ``calibration`` key, else the controller's registered default
        (:attr:`dualfuel_ros.control.registry.Controller.calibration`), else the package's.
        """
        if isinstance(self.calibration, dict) and controller in self.calibration:
            return self.calibration[controller]
        if self.calibration and not isinstance(self.calibration, dict):
            return self.calibration
        return registry.get(controller).calibration or DEFAULT_CALIBRATION

    def value(self, signal: str, t: float) -> float:
        """Return the scheduled value of ``signal`` at simulated time ``t`` (s).

        A step applies strictly after its ``at`` instant (the paper's "still 8 CAD at 5 s"); a
        ramp goes linearly from the value before it to the new value over ``ramp`` seconds.
        """
        v = self.initial[signal]
        for ch in self.changes:
            if signal not in ch.values:
                continue
            if t <= ch.at + 1e-9:
                break
            new = ch.values[signal]
            if ch.ramp > 0.0 and t < ch.at + ch.ramp:
                v = v + (new - v) * (t - ch.at) / ch.ramp
                break
            v = new
        return v

    def demand_at(self, t: float) -> dict:
        """Return the operating-point demand to the plant at simulated time ``t`` (s).

        Keys as ``engine.plant.Demand``: speed rpm, p_im bar absolute, t_im K, phi_di, phi_ng, egr.
        """
        return {"speed": self.value("speed", t), "p_im": self.value("p_im_gauge", t) + ATMOSPHERE,
                "t_im": self.value("t_im", t), "phi_di": self.value("phi_di", t),
                "phi_ng": self.value("phi_ng", t), "egr": self.value("egr", t)}

    def change_times(self) -> list[float]:
        """Instants at which an operating condition ends and the next begins."""
        return [ch.at for ch in self.changes]


def _err(path, key, value, allowed):
    return CaseError(f"{path}: {key}={value!r}: {allowed}")


def number(path, key, value, lo=-math.inf, hi=math.inf, unit="", error: type = None) -> float:
    """Check that ``value`` is a number in [lo, hi].

    Otherwise ``error`` (default :class:`CaseError`) names the file, key, value and range.
    """
    error = error or CaseError
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise error(f"{path}: {key}={value!r}: must be a number")
    value = float(value)
    if not math.isfinite(value) or not lo <= value <= hi:
        u = f" {unit}" if unit else ""
        raise error(f"{path}: {key}={value!r}: must be between {lo:g} and {hi:g}{u}")
    return value


_number = number


def _unknown(path, where, got: dict, allowed: set):
    extra = sorted(set(got) - allowed)
    if extra:
        raise _err(path, f"{where}{extra[0]}", got[extra[0]],
                   f"unknown key; allowed: {', '.join(sorted(allowed))}")


def _signals(path, where, values, require_all):
    if not isinstance(values, dict):
        raise _err(path, where.rstrip("."), values, "must be a mapping of signal: value")
    _unknown(path, where, values, set(SIGNALS))
    if require_all:
        missing = [s for s in SIGNALS if s not in values]
        if missing:
            raise _err(path, f"{where}{missing[0]}", None, f"missing; {where.rstrip('.')} needs "
                       f"{', '.join(SIGNALS)}")
    out = {}
    for name, v in values.items():
        lo, hi, unit, _ = SIGNALS[name]
        out[name] = _number(path, f"{where}{name}", v, lo, hi, unit)
    return out


def parse_case(doc, path: str = "<case>") -> Case:
    """Validate a loaded YAML document and build a :class:`Case`."""
    if not isinstance(doc, dict):
        raise CaseError(f"{path}: a case file must be a YAML mapping, got {type(doc).__name__}")
    _unknown(path, "", doc, TOP_KEYS)
    for key in ("name", "duration", "initial", "controllers"):
        if key not in doc:
            raise _err(path, key, None,
                       "missing; required keys: name, duration, initial, controllers")
    name = doc["name"]
    if not isinstance(name, str) or not name.strip() or "/" in name:
        raise _err(path, "name", name, "must be a non-empty string without '/'")
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise _err(path, "description", description, "must be a string")
    duration = _number(path, "duration", doc["duration"], 0.05, 3600.0, "s")
    seed = doc.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _err(path, "seed", seed, "must be a whole number >= 0")
    ctrls = _controllers(path, doc["controllers"])
    shadow = doc.get("shadow", True)
    if not isinstance(shadow, bool):
        raise _err(path, "shadow", shadow, "must be true or false")
    calibration = _calibration(path, doc.get("calibration", ""))
    initial = _signals(path, "initial.", doc["initial"], require_all=True)
    raw_changes = doc.get("changes", []) or []
    if not isinstance(raw_changes, list):
        raise _err(path, "changes", raw_changes, "must be a list")
    changes, last = [], 0.0
    for i, ch in enumerate(raw_changes):
        where = f"changes[{i}]."
        if not isinstance(ch, dict):
            raise _err(path, f"changes[{i}]", ch, "must be a mapping with at, ramp, set")
        _unknown(path, where, ch, CHANGE_KEYS)
        if "at" not in ch or "set" not in ch:
            raise _err(path, f"{where}{'at' if 'at' not in ch else 'set'}", None, "missing")
        at = _number(path, f"{where}at", ch["at"], 0.0, duration, "s (within duration)")
        if at < last:
            raise _err(path, f"{where}at", at,
                       f"must not be before the previous change at {last:g} s")
        ramp = _number(path, f"{where}ramp", ch.get("ramp", 0.0), 0.0, duration, "s")
        values = _signals(path, f"{where}set.", ch["set"], require_all=False)
        if not values:
            raise _err(path, f"{where}set", ch["set"], "must set at least one signal")
        changes.append(Change(at, ramp, values))
        last = at + ramp
    plant = doc.get("plant", {}) or {}
    if not isinstance(plant, dict):
        raise _err(path, "plant", plant, "must be a mapping")
    _unknown(path, "plant.", plant, PLANT_KEYS)
    plant_out = {}
    if "motored_cycles" in plant:
        mc = plant["motored_cycles"]
        if isinstance(mc, bool) or not isinstance(mc, int) or not 0 <= mc <= 100:
            raise _err(path, "plant.motored_cycles", mc, "must be a whole number 0-100")
        plant_out["motored_cycles"] = mc
    for key in ("ignition_variability", "burn_variability"):
        if key in plant:
            plant_out[key] = _number(path, f"plant.{key}", plant[key], 0.0, 0.5)
    if "wall_heat_scale" in plant:
        plant_out["wall_heat_scale"] = _number(path, "plant.wall_heat_scale",
                                               plant["wall_heat_scale"], *WALL_HEAT_SCALE_RANGE)
    plant_out["sensors"] = _sensors(path, plant.get("sensors"))
    faults = doc.get("faults", []) or []
    if not isinstance(faults, list):
        raise _err(path, "faults", faults, "must be a list")
    faults = tuple(_fault(path, i, f, duration) for i, f in enumerate(faults))
    cylinders, variation = _cylinders(path, doc)
    engine = _engine(path, doc.get("engine", DEFAULT_ENGINE), cylinders)
    limits = None
    if "limits" in doc:
        try:
            limits = check_limits(doc["limits"], f"{path}: limits",
                                  load_engine(engine).limits)
        except ValueError as exc:
            raise CaseError(str(exc)) from None
    source = doc.get("ca50_source", "sensor")
    if source not in CA50_SOURCES:
        raise _err(path, "ca50_source", source, f"must be one of {', '.join(CA50_SOURCES)}")
    egr_estimate = doc.get("egr_estimate", "this_cycle")
    if egr_estimate not in EGR_ESTIMATES:
        raise _err(path, "egr_estimate", egr_estimate,
                   f"must be one of {', '.join(EGR_ESTIMATES)}")
    return Case(name=name, description=description, duration=duration, seed=seed,
                controllers=tuple(ctrls), shadow=shadow, initial=initial, changes=tuple(changes),
                plant=plant_out, faults=tuple(faults), path=str(path), cylinders=cylinders,
                cylinder_variation=variation, ca50_source=source,
                calibration=calibration, engine=engine, limits=limits,
                egr_estimate=egr_estimate)


def _engine(path, value, cylinders: int) -> str:
    """Check the ``engine`` key: the engine file must load and have ``cylinders`` cylinders.

    Returns the name (a file of config/engines/) or the file's absolute path (a relative path is
    looked up beside the case file first), so the case can be copied elsewhere and still run.
    """
    if not isinstance(value, str) or not value.strip():
        raise _err(path, "engine", value, "must be a name in config/engines/ or a file path")
    try:
        engine = load_engine(value, base=Path(path).parent)
        engine.order_for(cylinders)
    except EngineFileError as exc:
        raise CaseError(f"{path}: engine: {exc}") from None
    except ValueError as exc:
        raise _err(path, "cylinders", cylinders, str(exc)) from None
    bare = "/" not in value and not value.endswith((".yaml", ".yml"))
    return value if bare else engine.path


def _controllers(path, value) -> list[str]:
    """Check the ``controllers`` key: distinct registered controllers (a name or a list)."""
    ctrls = [value] if isinstance(value, str) else value
    known = registry.names()
    if not isinstance(ctrls, list) or not ctrls or any(c not in known for c in ctrls) \
            or len(set(ctrls)) != len(ctrls):
        raise _err(path, "controllers", value, f"must be a list of distinct names from "
                   f"{list(known)} (the registered controllers)")
    return ctrls


def _sensors(path, sensors) -> dict:
    """``plant.sensors``: every sensor's error model, the defaults filled in.

    ``ideal`` / ``realistic`` (or a mapping's ``default`` key, default ``realistic``) says what
    a sensor the case does not name gets: :data:`~dualfuel_ros.engine.sensors.IDEAL` or
    :data:`~dualfuel_ros.engine.sensors.DEFAULT_SENSORS`. A named sensor gets exactly the keys
    it sets (the others 0). Returns sensor -> {key: value} for every sensor of
    :data:`SENSOR_NAMES` (and ``cylinder_pressure`` when given), so parsing the result again
    gives the same models.
    """
    from dualfuel_ros.engine.sensors import DEFAULT_SENSORS, IDEAL
    if sensors is None:
        sensors = {}
    if isinstance(sensors, str):
        sensors = {"default": sensors}
    if not isinstance(sensors, dict):
        raise _err(path, "plant.sensors", sensors, f"must be one of {', '.join(SENSOR_DEFAULTS)} "
                   "or a mapping sensor: {noise, bias, lag, resolution}")
    default = sensors.get("default", "realistic")
    if default not in SENSOR_DEFAULTS:
        where = "plant.sensors" if len(sensors) == 1 else "plant.sensors.default"
        raise _err(path, where, default, f"must be one of {', '.join(SENSOR_DEFAULTS)}")
    _unknown(path, "plant.sensors.", sensors, {*SENSOR_NAMES, "cylinder_pressure", "default"})
    out = {}
    for sname in SENSOR_NAMES:
        if sname not in sensors:
            spec = DEFAULT_SENSORS[sname] if default == "realistic" else IDEAL
            out[sname] = {k: float(getattr(spec, k)) for k in SENSOR_KEYS_ORDER
                          if getattr(spec, k)}
            continue
        spec = sensors[sname]
        if not isinstance(spec, dict):
            raise _err(path, f"plant.sensors.{sname}", spec,
                       f"must be a mapping of {', '.join(SENSOR_KEYS_ORDER)}")
        _unknown(path, f"plant.sensors.{sname}.", spec, SENSOR_KEYS)
        out[sname] = {k: _number(path, f"plant.sensors.{sname}.{k}", v, *SENSOR_LIMITS[k])
                      for k, v in spec.items()}
    if "cylinder_pressure" in sensors:
        out["cylinder_pressure"] = _pressure_sensor(path, sensors["cylinder_pressure"])
    return out


def _calibration(path, value) -> str | dict:
    """Check the ``calibration`` key: a set's name, or a mapping controller -> name."""
    names = ", ".join(CALIBRATION_FILES)
    if isinstance(value, dict):
        known = registry.names()
        for controller, name in value.items():
            if controller not in known:
                raise _err(path, "calibration", value,
                           f"keys must be registered controllers: {list(known)}")
            if name not in CALIBRATION_FILES:
                raise _err(path, f"calibration.{controller}", name, f"must be one of {names}")
        return dict(value)
    if value != "" and value not in CALIBRATION_FILES:
        raise _err(path, "calibration", value,
                   f"must be one of {names}, or a mapping controller -> one of them")
    return value


def _cylinders(path, doc) -> tuple[int, dict]:
    """``cylinders`` (1-6) and ``cylinder_variation`` (SD per deviation, and a seed)."""
    n = doc.get("cylinders", 1)
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_CYLINDERS:
        raise _err(path, "cylinders", n, f"must be a whole number 1-{MAX_CYLINDERS}")
    var = doc.get("cylinder_variation")
    if var is None:
        return n, {}
    if not isinstance(var, dict):
        raise _err(path, "cylinder_variation", var, "must be a mapping of "
                   f"{', '.join(sorted(VARIATION_KEYS))}")
    if n == 1:
        raise _err(path, "cylinder_variation", var, "needs cylinders: 2-6 (one cylinder is its "
                   "own nominal)")
    _unknown(path, "cylinder_variation.", var, VARIATION_KEYS)
    out = {}
    for key, value in var.items():
        where = f"cylinder_variation.{key}"
        if key == "seed":
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise _err(path, where, value, "must be a whole number >= 0")
            out[key] = value
        else:
            _, lo, hi, unit, _ = VARIATION[key]
            out[key] = _number(path, where, value, lo, hi, unit)
    return n, out


def _pressure_sensor(path, spec) -> dict:
    """``plant.sensors.cylinder_pressure``: the fields of the pressure sensor with their ranges."""
    where = "plant.sensors.cylinder_pressure"
    if not isinstance(spec, dict):
        raise _err(path, where, spec,
                   f"must be a mapping of {', '.join(PRESSURE_SENSOR_LIMITS)}")
    _unknown(path, f"{where}.", spec, set(PRESSURE_SENSOR_LIMITS))
    return {k: _number(path, f"{where}.{k}", v, *PRESSURE_SENSOR_LIMITS[k])
            for k, v in spec.items()}


def _fault(path, i, f, duration) -> dict:
    from dualfuel_ros.engine.sensors import FAULT_TYPES
    where = f"faults[{i}]."
    if not isinstance(f, dict):
        raise _err(path, f"faults[{i}]", f,
                   "must be a mapping with type, start, end (and sensor, value)")
    _unknown(path, where, f, FAULT_KEYS)
    for key in ("type", "start", "end"):
        if key not in f:
            raise _err(path, f"{where}{key}", None, "missing")
    if f["type"] not in FAULT_TYPES:
        raise _err(path, f"{where}type", f["type"], f"must be one of {', '.join(FAULT_TYPES)}")
    start = _number(path, f"{where}start", f["start"], 0.0, duration, "s (within duration)")
    end = _number(path, f"{where}end", f["end"], 0.0, duration + 1e-9, "s (within duration)")
    if end <= start:
        raise _err(path, f"{where}end", end, f"must be after start ({start:g} s)")
    out = {"type": f["type"], "start": start, "end": end}
    if f["type"] != "soi_loss":
        sensor = f.get("sensor")
        if sensor not in SENSOR_NAMES:
            raise _err(path, f"{where}sensor", sensor, f"must be one of {', '.join(SENSOR_NAMES)}")
        out["sensor"] = sensor
    elif "sensor" in f:
        raise _err(path, f"{where}sensor", f["sensor"], "a soi_loss fault has no sensor")
    if f["type"] == "bias":
        if "value" not in f:
            raise _err(path, f"{where}value", None, "missing: a bias fault needs the offset")
        out["value"] = _number(path, f"{where}value", f["value"])
    elif "value" in f:
        raise _err(path, f"{where}value", f["value"], "only a bias fault takes a value")
    return out


def read_yaml(path: Path, kind: str = "case file", error: type = None):
    """Load the YAML document of ``path``.

    ``error`` (default :class:`CaseError`) names the file and, for invalid YAML, the line and
    column.
    """
    error = error or CaseError
    try:
        text = path.read_text()
    except OSError as exc:
        raise error(f"{path}: cannot read {kind}: {exc.strerror or exc}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        raise error(f"{path}: not valid YAML{where}: {getattr(exc, 'problem', exc)}") from None


def load_case(path) -> Case:
    """Read and validate a case file; :class:`CaseError` names the problem."""
    path = Path(path)
    return parse_case(read_yaml(path), str(path))


def case_document(case: Case) -> dict:
    """Return the YAML document of ``case`` (parse_case of it gives the same case back)."""
    doc = {"name": case.name, "description": case.description, "duration": case.duration,
           "seed": case.seed, "controllers": list(case.controllers), "shadow": case.shadow,
           "initial": dict(case.initial),
           "changes": [{"at": ch.at, "ramp": ch.ramp, "set": dict(ch.values)}
                       for ch in case.changes]}
    if case.plant:
        doc["plant"] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in case.plant.items()}
    if case.faults:
        doc["faults"] = list(case.faults)
    if case.cylinders != 1:
        doc["cylinders"] = case.cylinders
    if case.cylinder_variation:
        doc["cylinder_variation"] = dict(case.cylinder_variation)
    if case.ca50_source != "sensor":
        doc["ca50_source"] = case.ca50_source
    if case.calibration:
        doc["calibration"] = case.calibration
    if case.engine != DEFAULT_ENGINE:
        doc["engine"] = case.engine
    if case.limits is not None:
        doc["limits"] = dict(case.limits)
    if case.egr_estimate != "this_cycle":
        doc["egr_estimate"] = case.egr_estimate
    return doc


def materialise(case: Case, folder) -> Case:
    """Write ``case`` to ``folder/<name>.yaml`` and return it with that path.

    The test bench node reads its schedule from a file, which must be the case actually run (a
    shortened or edited copy included).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{case.name}.yaml"
    path.write_text(yaml.safe_dump(case_document(case), sort_keys=False))
    return parse_case(yaml.safe_load(path.read_text()), str(path))
