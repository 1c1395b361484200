"""Sweep files: many closed-loop scenarios from base cases and perturbations, checked on load.

A sweep file is YAML (``config/sweeps/``)::

    name: table4_closed_loop
    description: Table 4's measurement errors in closed loop
    cases: [case1]              # base cases: a name in config/cases/ or a path (relative to the
                                # sweep file's folder, then the current folder)
    controllers: all            # the built-in ones; or a list of registered controllers
                                # (plug-ins are named: controllers: [my_law])
    duration: 10.0              # optional: replaces each base case's duration, s
    engine: table1              # optional: replaces each base case's engine (a name in
                                # config/engines/ or a path relative to the sweep file's folder)
    seed: 0                     # seed of every random draw (each scenario draws independently)
    scenarios: 1                # draws per variant and base case (default 1; a variant may
                                # set its own ``scenarios``)
    variants:                   # named perturbation sets (default: one, "nominal", unperturbed)
      - name: p_ivc+0.05bar
        sensors: {p_ivc: {bias: 0.05}}

A variant may hold, each value a number or a distribution (``{uniform: [lo, hi]}``,
``{normal: [mean, sd]}``, ``{choice: [a, b, ...]}``):

- ``sensors.<sensor>.{noise, bias, lag}``: the plant's sensors (as in a case file);
- ``signals.<phi_di|phi_ng|egr>.{bias, scale}``: errors on the controllers' inputs that the plant
  has no sensor for (``egr``: the EGR estimate); measured = true (1 + scale) + bias;
- ``model.<coefficient>.{bias, scale}``: error of the controllers' CA50 model (c1 ... k_c,
  x_r_mean) against the calibration;
- ``plant.wall_heat_scale``: the multiplier on the plant's wall heat transfer (0.5-2);
- ``plant.{ignition_variability, burn_variability}``: cycle-to-cycle variability; ``plant.seed:
  random`` draws the plant's noise seed per scenario (default: the base case's seed);
- ``plant.cylinder_variation.<deviation>``: the SD of a cylinder-to-cylinder deviation of a
  multi-cylinder base case (``engine.multicylinder.VARIATION``); ``plant.cylinder_seed: random``
  draws the cylinders' deviations anew per scenario;
- ``operating_point.<signal>``: the first operating condition (signals of a case's ``initial``);
- ``transitions: {count, ramp, set: {<signal>: ...}}``: replaces the base case's changes with
  ``count`` changes at equal intervals, each setting every signal of ``set`` to a new draw, over
  a ramp of ``ramp`` s.

Operating-point draws must stay inside the case-file limits (``cases.SIGNALS``), so only
``uniform`` and ``choice`` (or a number) are allowed there. Errors name the file, the key, the
value and what is allowed (:class:`SweepError`).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dualfuel_ros.cases import (
    CONTROLLERS,
    SIGNALS,
    CaseError,
    case_document,
    load_case,
    number,
    parse_case,
    read_yaml,
)
from dualfuel_ros.control import registry
from dualfuel_ros.engine.description import EngineFileError, load_engine
from dualfuel_ros.engine.multicylinder import VARIATION
from dualfuel_ros.engine.plant import SENSOR_NAMES, WALL_HEAT_SCALE_RANGE
from dualfuel_ros.model.coefficients import PARAMETER_NAMES
from dualfuel_ros.resources import config_path

TOP_KEYS = {"name", "description", "cases", "controllers", "duration", "seed", "scenarios",
            "variants", "engine"}
VARIANT_KEYS = {"name", "scenarios", "sensors", "signals", "model", "plant", "operating_point",
                "transitions"}
SENSOR_KEYS = ("noise", "bias", "lag")
SIGNAL_TARGETS = ("phi_di", "phi_ng", "egr")
ERROR_KEYS = ("bias", "scale")
PLANT_KEYS = ("ignition_variability", "burn_variability", "wall_heat_scale", "seed",
              "cylinder_variation", "cylinder_seed")
TRANSITION_KEYS = {"count", "ramp", "set"}
DISTRIBUTIONS = ("uniform", "normal", "choice")
NAME = re.compile(r"^[A-Za-z0-9_.+-]+$")
MAX_SCENARIOS = 1_000_000


class SweepError(ValueError):
    """A sweep file that cannot be run; the message names file, key, value and what is allowed."""


def _err(path, key, value, allowed):
    return SweepError(f"{path}: {key}={value!r}: {allowed}")


@dataclass(frozen=True)
class Dist:
    """A value of a perturbation: a constant or a distribution to draw from."""

    kind: str          # "const", "uniform", "normal", "choice", "seed" (a random seed)
    args: tuple

    def draw(self, rng: np.random.Generator) -> float:
        """One value (a constant draws nothing, so it does not shift the other draws)."""
        if self.kind == "const":
            return self.args[0]
        if self.kind == "seed":
            return float(rng.integers(0, 2**31 - 1))
        if self.kind == "uniform":
            return float(rng.uniform(*self.args))
        if self.kind == "normal":
            return float(rng.normal(*self.args))
        return float(self.args[int(rng.integers(len(self.args)))])

    def bounds(self) -> tuple[float, float]:
        """Smallest and largest value it can take (normal: unbounded)."""
        if self.kind == "normal":
            return -math.inf, math.inf
        return min(self.args), max(self.args)


def _number(path, key, value, lo=-math.inf, hi=math.inf, unit=""):
    return number(path, key, value, lo, hi, unit, error=SweepError)


def _dist(path, key, value, lo=-math.inf, hi=math.inf, unit="", bounded=False) -> Dist:
    """Read a number or a one-key mapping {uniform|normal|choice: [...]} inside [lo, hi]."""
    if not isinstance(value, dict):
        return Dist("const", (_number(path, key, value, lo, hi, unit),))
    allowed = ("uniform", "choice") if bounded else DISTRIBUTIONS
    if len(value) != 1 or next(iter(value)) not in allowed:
        forms = ", ".join(f"{{{a}: [...]}}" for a in allowed)
        raise _err(path, key, value, f"must be a number or one of {forms}")
    kind, args = next(iter(value.items()))
    where = f"{key}.{kind}"
    if not isinstance(args, list) or not args:
        raise _err(path, where, args, "must be a list of numbers")
    if kind == "choice":
        return Dist(kind, tuple(_number(path, where, a, lo, hi, unit) for a in args))
    if len(args) != 2:
        form = "[low, high]" if kind == "uniform" else "[mean, sd]"
        raise _err(path, where, args, f"must be {form}")
    if kind == "uniform":
        a, b = (_number(path, where, a, lo, hi, unit) for a in args)
        if not a < b:
            raise _err(path, where, args, "low must be below high")
        return Dist(kind, (a, b))
    mean = _number(path, where, args[0], lo, hi, unit)
    sd = _number(path, where, args[1], 0.0)
    return Dist(kind, (mean, sd))


def _mapping(path, key, value):
    if not isinstance(value, dict):
        raise _err(path, key, value, "must be a mapping")
    return value


def _unknown(path, where, got: dict, allowed):
    extra = sorted(set(got) - set(allowed), key=str)
    if extra:
        raise _err(path, f"{where}{extra[0]}", got[extra[0]],
                   f"unknown key; allowed: {', '.join(sorted(allowed))}")


def _errors(path, where, value, targets, keys, nonneg=()):
    out = {}
    _unknown(path, where, _mapping(path, where.rstrip("."), value), targets)
    for target, spec in value.items():
        w = f"{where}{target}."
        _unknown(path, w, _mapping(path, w.rstrip("."), spec), keys)
        for k, v in spec.items():
            lo = 0.0 if k in nonneg else -math.inf
            out[f"{where}{target}.{k}"] = _dist(path, f"{w}{k}", v, lo, bounded=k in nonneg)
    return out


def _signals(path, where, value):
    _unknown(path, where, _mapping(path, where.rstrip("."), value), SIGNALS)
    out = {}
    for name, v in value.items():
        lo, hi, unit, _ = SIGNALS[name]
        out[name] = _dist(path, f"{where}{name}", v, lo, hi, unit, bounded=True)
    return out


@dataclass(frozen=True)
class Variant:
    """A named set of perturbations (flattened keys such as ``sensors.p_ivc.bias``)."""

    name: str
    perturbations: dict                  # key -> Dist (sensors., signals., model., plant.)
    operating_point: dict = field(default_factory=dict)   # signal -> Dist
    transitions: dict | None = None      # {"count": int, "ramp": Dist, "set": {signal: Dist}}
    random_seed: bool = False
    scenarios: int | None = None         # draws of this variant (default: the sweep's)


def _count(path, key, value):
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_SCENARIOS:
        raise _err(path, key, value, f"must be a whole number 1-{MAX_SCENARIOS}")
    return value


def _variant(path, i, doc, duration) -> Variant:
    where = f"variants[{i}]."
    if not isinstance(doc, dict):
        raise _err(path, f"variants[{i}]", doc, "must be a mapping with a name")
    _unknown(path, where, doc, VARIANT_KEYS)
    name = doc.get("name")
    if not isinstance(name, str) or not NAME.match(name):
        raise _err(path, f"{where}name", name, "must be a name of letters, digits and _ . + -")
    draws = _count(path, f"{where}scenarios", doc["scenarios"]) if "scenarios" in doc else None
    pert = {}
    if "sensors" in doc:
        pert.update(_errors(path, f"{where}sensors.", doc["sensors"], SENSOR_NAMES, SENSOR_KEYS,
                            nonneg=("noise", "lag")))
    if "signals" in doc:
        pert.update(_errors(path, f"{where}signals.", doc["signals"], SIGNAL_TARGETS, ERROR_KEYS))
    if "model" in doc:
        pert.update(_errors(path, f"{where}model.", doc["model"], PARAMETER_NAMES, ERROR_KEYS))
    random_seed = False
    if "plant" in doc:
        plant = _mapping(path, f"{where}plant", doc["plant"])
        _unknown(path, f"{where}plant.", plant, PLANT_KEYS)
        for k, v in plant.items():
            if k in ("seed", "cylinder_seed"):
                if v != "random":
                    raise _err(path, f"{where}plant.{k}", v,
                               "must be 'random' (a seed per scenario)")
                if k == "seed":
                    random_seed = True
                else:
                    pert[f"{where}plant.cylinder_seed"] = Dist("seed", ())
            elif k == "cylinder_variation":
                w = f"{where}plant.cylinder_variation."
                _unknown(path, w, _mapping(path, w.rstrip("."), v), VARIATION)
                for key, value in v.items():
                    _, lo, hi, unit, _ = VARIATION[key]
                    pert[f"{w}{key}"] = _dist(path, f"{w}{key}", value, lo, hi, unit,
                                              bounded=True)
            else:
                lo, hi = WALL_HEAT_SCALE_RANGE if k == "wall_heat_scale" else (0.0, 0.5)
                pert[f"{where}plant.{k}"] = _dist(path, f"{where}plant.{k}", v, lo, hi,
                                                  bounded=True)
    op = _signals(path, f"{where}operating_point.", doc.get("operating_point", {}) or {})
    transitions = None
    if "transitions" in doc:
        tr = _mapping(path, f"{where}transitions", doc["transitions"])
        _unknown(path, f"{where}transitions.", tr, TRANSITION_KEYS)
        count = tr.get("count")
        if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 1000:
            raise _err(path, f"{where}transitions.count", count, "must be a whole number 1-1000")
        if "set" not in tr:
            raise _err(path, f"{where}transitions.set", None,
                       "missing: the signals each change sets")
        sets = _signals(path, f"{where}transitions.set.", tr["set"])
        if not sets:
            raise _err(path, f"{where}transitions.set", tr["set"], "must name at least one signal")
        ramp = _dist(path, f"{where}transitions.ramp", tr.get("ramp", 0.0), 0.0, 3600.0, "s",
                     bounded=True)
        interval = duration / (count + 1) if duration is not None else math.inf
        if ramp.bounds()[1] >= interval:
            raise _err(path, f"{where}transitions.ramp", tr.get("ramp"),
                       f"must stay below the interval between changes, {interval:g} s")
        transitions = {"count": count, "ramp": ramp, "set": sets}
    prefix = where
    pert = {k[len(prefix):]: v for k, v in pert.items()}
    return Variant(name, pert, op, transitions, random_seed, draws)


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file."""

    name: str
    description: str
    cases: tuple            # Case objects
    controllers: tuple
    seed: int
    scenarios: int
    variants: tuple
    duration: float | None = None
    path: str = ""

    def scenario_count(self) -> int:
        """Scenarios in the sweep (each runs every controller)."""
        return len(self.cases) * sum(self.draws(v) for v in self.variants)

    def draws(self, variant: Variant) -> int:
        """Scenarios of ``variant`` per base case."""
        return variant.scenarios or self.scenarios

    def fingerprint(self) -> str:
        """Hash of everything that decides the results (not the file's comments or layout)."""
        doc = {"cases": [case_document(c) for c in self.cases], "controllers": self.controllers,
               "seed": self.seed, "scenarios": self.scenarios, "duration": self.duration,
               "variants": [repr(v) for v in self.variants]}
        text = json.dumps(doc, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def perturbation_keys(self) -> list[str]:
        """Every perturbation key any variant sets (a column of the results each)."""
        return sorted({k for v in self.variants for k in v.perturbations})


def _resolve_case(path: Path, name) -> Path:
    for candidate in (path.parent / name, Path(name), config_path("cases", name),
                      config_path("cases", f"{name}.yaml")):
        if candidate.is_file():
            return candidate
    raise SweepError(f"{path}: cases: {name!r}: not found (looked beside the sweep file, in the "
                     f"current folder and in {config_path('cases')})")


def parse_sweep(doc, path: str = "<sweep>") -> Sweep:
    """Validate a loaded YAML document and build a :class:`Sweep`."""
    if not isinstance(doc, dict):
        raise SweepError(f"{path}: a sweep file must be a YAML mapping, got {type(doc).__name__}")
    _unknown(path, "", doc, TOP_KEYS)
    for key in ("name", "cases", "controllers"):
        if key not in doc:
            raise _err(path, key, None, "missing; required keys: name, cases, controllers")
    name = doc["name"]
    if not isinstance(name, str) or not NAME.match(name):
        raise _err(path, "name", name, "must be a name of letters, digits and _ . + -")
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise _err(path, "description", description, "must be a string")
    duration = doc.get("duration")
    if duration is not None:
        duration = _number(path, "duration", duration, 0.05, 3600.0, "s")
    raw_cases = doc["cases"]
    if isinstance(raw_cases, str):
        raw_cases = [raw_cases]
    if not isinstance(raw_cases, list) or not raw_cases \
            or not all(isinstance(c, str) for c in raw_cases):
        raise _err(path, "cases", doc["cases"], "must be a list of case names or case-file paths")
    engine = _engine(path, doc["engine"]) if "engine" in doc else None
    cases = []
    for c in raw_cases:
        try:
            case = load_case(_resolve_case(Path(path), c))
            if engine is not None:
                case = _with(case, engine=engine)
        except CaseError as exc:
            raise SweepError(f"{path}: cases: {exc}") from None
        if duration is not None:
            case = _with(case, duration=duration)
        cases.append(case)
    analyzed = [c.name for c in cases if c.ca50_source != "sensor"]
    if analyzed:
        raise _err(path, "cases", analyzed[0], "ca50_source: analyzer is not supported in sweeps "
                   "yet (the loop without DDS has no combustion analyzer); allowed: sensor")
    if len({c.name for c in cases}) != len(cases):
        raise _err(path, "cases", raw_cases, "must name distinct cases")
    ctrls = doc["controllers"]
    if ctrls == "all":
        ctrls = list(CONTROLLERS)
    if isinstance(ctrls, str):
        ctrls = [ctrls]
    known = registry.names()
    if not isinstance(ctrls, list) or not ctrls or any(c not in known for c in ctrls) \
            or len(set(ctrls)) != len(ctrls):
        raise _err(path, "controllers", doc["controllers"],
                   f"must be 'all' or a list of distinct names from {list(known)} (the "
                   f"registered controllers; 'all' = the built-in {', '.join(CONTROLLERS)})")
    seed = doc.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _err(path, "seed", seed, "must be a whole number >= 0")
    scenarios = _count(path, "scenarios", doc.get("scenarios", 1))
    raw_variants = doc.get("variants", [{"name": "nominal"}])
    if not isinstance(raw_variants, list) or not raw_variants:
        raise _err(path, "variants", raw_variants, "must be a non-empty list of variants")
    shortest = min(c.duration for c in cases)
    variants = tuple(_variant(path, i, v, shortest) for i, v in enumerate(raw_variants))
    for i, v in enumerate(variants):
        cyl = [k for k in v.perturbations if k.startswith("plant.cylinder_")]
        single = [c.name for c in cases if c.cylinders == 1]
        if cyl and single:
            raise _err(path, f"variants[{i}].{cyl[0]}", raw_variants[i]["plant"],
                       f"needs base cases with cylinders: 2-6 (single-cylinder: {single[0]})")
    names = [v.name for v in variants]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise _err(path, "variants", dup, "variant names must be distinct")
    return Sweep(name, description, tuple(cases), tuple(ctrls), seed, scenarios, variants,
                 duration, str(path))


def _engine(path, value) -> str:
    """Check the sweep's ``engine``; return the name (config/engines/) or the file's path."""
    if not isinstance(value, str) or not value.strip():
        raise _err(path, "engine", value, "must be a name in config/engines/ or a file path")
    try:
        engine = load_engine(value, base=Path(path).parent)
    except EngineFileError as exc:
        raise SweepError(f"{path}: engine: {exc}") from None
    bare = "/" not in value and not value.endswith((".yaml", ".yml"))
    return value if bare else engine.path


def load_sweep(path) -> Sweep:
    """Read and validate a sweep file; :class:`SweepError` names the problem."""
    path = Path(path)
    return parse_sweep(read_yaml(path, "sweep file", SweepError), str(path))


def _with(case, **changes):
    doc = {**case_document(case), **changes}
    if "duration" in changes:
        doc["changes"] = [c for c in doc["changes"] if c["at"] <= changes["duration"]]
        doc["faults"] = [f for f in doc.get("faults", []) if f["end"] <= changes["duration"]]
    return parse_case(doc, case.path)


@dataclass(frozen=True)
class Scenario:
    """One closed-loop scenario, to run with every controller.

    It is a case, plus the errors the loop adds (``signals``, ``model``), with the drawn value of
    every perturbation.
    """

    id: str
    variant: str
    base: str
    draw: int
    case_doc: dict
    values: dict            # perturbation key -> drawn value
    controllers: tuple


def scenarios(sweep: Sweep):
    """Yield every scenario of the sweep, in a fixed order.

    Each draws from its own generator, so a scenario is the same whichever worker runs it and
    whatever else has run.
    """
    for ci, case in enumerate(sweep.cases):
        for vi, variant in enumerate(sweep.variants):
            for draw in range(sweep.draws(variant)):
                rng = np.random.default_rng([sweep.seed, ci, vi, draw])
                yield _scenario(sweep, case, variant, draw, rng)


def _scenario(sweep, case, variant, draw, rng) -> Scenario:
    doc = case_document(case)
    values = {k: d.draw(rng) for k, d in sorted(variant.perturbations.items())}
    for name, d in variant.operating_point.items():
        doc["initial"][name] = d.draw(rng)
    if variant.transitions:
        tr = variant.transitions
        interval = doc["duration"] / (tr["count"] + 1)
        doc["changes"] = [{"at": round(interval * (j + 1), 6), "ramp": tr["ramp"].draw(rng),
                           "set": {s: d.draw(rng) for s, d in tr["set"].items()}}
                          for j in range(tr["count"])]
    if variant.random_seed:
        doc["seed"] = int(rng.integers(0, 2**31 - 1))
    plant = doc.setdefault("plant", {})
    sensors = {k: dict(v) for k, v in plant.get("sensors", {}).items()}
    for key, v in values.items():
        part = key.split(".")
        if part[0] == "sensors":
            sensors.setdefault(part[1], {})[part[2]] = v
        elif key == "plant.cylinder_seed":
            doc.setdefault("cylinder_variation", {})["seed"] = int(v)
        elif part[0] == "plant" and part[1] == "cylinder_variation":
            doc.setdefault("cylinder_variation", {})[part[2]] = v
        elif part[0] == "plant":
            plant[part[1]] = v
    if sensors:
        plant["sensors"] = sensors
    if not plant:
        doc.pop("plant")
    doc["name"] = f"{case.name}-{variant.name}-{draw:05d}"
    doc["controllers"] = list(sweep.controllers)
    return Scenario(doc["name"], variant.name, case.name, draw, doc, values, sweep.controllers)


def scenario_case(scenario: Scenario):
    """Return the scenario as a Case: what ``dualfuel run`` can run (no loop-only errors)."""
    return parse_case(scenario.case_doc, f"<scenario {scenario.id}>")
