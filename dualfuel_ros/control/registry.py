"""The controller registry: one descriptor per SOI controller, built in or installed.

A controller is a :class:`Controller`: its name (as case files use it), its per-cycle step, the
traces it publishes besides its SOI, the controllers it needs beside it, the node parameters of
its tuning and its default calibration. Everything that lists controllers (case parsing,
topics, the graph, the loop without DDS, ``dualfuel run``, sweeps, figures, the report and the
generated docs) reads this registry, so adding a controller touches no file of the package:

- the built-in ones (:mod:`dualfuel_ros.control.builtin`: the paper's adaptive and feedforward
  laws and the combined law) and
- those of any installed distribution

are entry points of the group :data:`GROUP` (``dualfuel_ros.controllers``), each naming a
:class:`Controller`::

    [project.entry-points."dualfuel_ros.controllers"]
    my_law = "my_package:CONTROLLER"

Topics follow from the name: the SOI on ``control/<name>/soi``, a trace ``x`` on
``control/<name>/x``. The step protocol is in docs/controllers.md. This module imports nothing
heavy (no numpy, no ROS): a step or a trace getter given as a ``"module:attribute"`` string is
imported only when a run needs it.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import operator
import re
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, Callable

GROUP = "dualfuel_ros.controllers"
"""Entry-point group through which a distribution adds controllers."""

NAME = re.compile(r"[a-z][a-z0-9_]*\Z")
"""What a controller's name may be: it becomes part of topic, trace and node names."""

RESERVED_TRACES = frozenset({
    "time", "ca50_ref", "speed", "phi_ng", "phi_di", "egr", "egr_estimate", "ca50",
    "ca50_measured", "soi", "soi_applied", "p_ivc", "t_ivc", "x_r", "soc", "imep", "ca50_spread",
    "cylinders"})
"""Trace keys of the plant and the test bench (a controller's trace must not take one)."""


class RegistryError(ValueError):
    """A controller that is not registered, or a descriptor or entry point that is not valid."""


def _load(target: str, what: str):
    """Import ``"module:attribute"`` (the attribute may be dotted)."""
    module, _, attr = target.partition(":")
    try:
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise RegistryError(f"{what}: cannot load {target!r}: {exc}") from None
    return obj


@dataclass(frozen=True)
class Trace:
    """A per-cycle value a controller publishes besides its SOI.

    Parameters
    ----------
    name : str
        Topic suffix: the trace is published on ``control/<controller>/<name>``.
    get : str or callable
        The value after a cycle, from the step: an attribute path of the step
        (``"law.alpha_bar"``) or a function ``step -> float``.
    key : str
        Its key in a run's traces (``run_loop``, ``traces_from_bag``); default
        ``<controller>_<name>``.
    description : str
        Meaning and unit, for the docs.
    """

    name: str
    get: str | Callable[[Any], float]
    key: str = ""
    description: str = ""

    def value(self, step) -> float:
        """Return the trace's value for ``step`` after its cycle."""
        return float(self.getter(step))

    @functools.cached_property
    def getter(self) -> Callable[[Any], Any]:
        """``get`` as a function of the step (an attribute path's getter, built once)."""
        return operator.attrgetter(self.get) if isinstance(self.get, str) else self.get


@dataclass(frozen=True)
class Parameter:
    """A tuning parameter: a ROS parameter of the controller's node, a keyword of its step.

    The type is that of ``default`` (float, int, bool or str); ``lo``/``hi`` bound a number,
    ``choices`` a string.
    """

    name: str
    default: float | int | bool | str
    description: str
    lo: float | None = None
    hi: float | None = None
    unit: str = ""
    choices: tuple = ()


@dataclass(frozen=True)
class Controller:
    """One registered SOI controller (see the module docstring).

    Parameters
    ----------
    name : str
        As case files name it (lowercase letters, digits, ``_``).
    step : str or callable
        ``"module:attribute"`` or the callable itself, called as
        ``step(coeffs, actuator, soi_initial, **keywords)`` for a new run; returns an object
        with ``inputs() -> (signal names, {signal: lag})`` and
        ``step(k, named) -> (soi, level, message)`` (docs/controllers.md).
    description : str
        One line for listings and the docs.
    traces : tuple of Trace
        What it publishes besides its SOI.
    needs : tuple of str
        Controllers that run beside this one, in shadow mode, whenever it drives with
        ``shadow: true`` (the adaptive law's feedforward fallback).
    run_keywords : str or callable, optional
        ``(names of the run's controllers) -> {keyword: value}``: what the step (and the node,
        as parameters of the same names) gets from the run's make-up, e.g. the adaptive law's
        ``fallback_to_feedforward``.
    parameters : tuple of Parameter
        Its tuning: node parameters of the generic ``controller`` executable, passed to
        ``step`` as keywords.
    calibration : str
        Default coefficient set (``config/params``; "" = the package default, ``operating``).
    feedback : bool
        Whether it closes a loop on the measured CA50 (the report's verdicts; open-loop
        controllers are judged on their mean steady-state error).
    node : str
        ``"module:Class"`` of a dedicated node; "" = the generic ``controller`` node. Its
        executable is ``<name>_controller`` either way.
    color : str
        Matplotlib colour of its curves ("" = the next of the cycle).
    """

    name: str
    step: str | Callable
    description: str = ""
    traces: tuple = ()
    needs: tuple = ()
    run_keywords: str | Callable | None = None
    parameters: tuple = ()
    calibration: str = ""
    feedback: bool = True
    node: str = ""
    color: str = ""

    @property
    def output(self) -> str:
        """Signal name of its SOI (what other steps name as an input)."""
        return f"soi_{self.name}"

    @property
    def node_name(self) -> str:
        """Name of its node in a graph (and of its dedicated executable)."""
        return f"{self.name}_controller"

    def topic(self, suffix: str = "soi") -> str:
        """Relative topic of its SOI or of a trace: ``control/<name>/<suffix>``."""
        return f"control/{self.name}/{suffix}"

    def trace_key(self, trace: Trace) -> str:
        """Key of ``trace`` in a run's traces."""
        return trace.key or f"{self.name}_{trace.name}"

    def trace_topics(self) -> dict[str, str]:
        """Return trace key -> topic of everything it publishes, its SOI first."""
        return {self.output: self.topic(), **{self.trace_key(t): self.topic(t.name)
                                             for t in self.traces}}

    def keywords(self, names) -> dict:
        """Return the step keywords (node parameters) of a run of controllers ``names``."""
        if self.run_keywords is None:
            return {}
        fn = (_load(self.run_keywords, f"controller {self.name}")
              if isinstance(self.run_keywords, str) else self.run_keywords)
        return dict(fn(tuple(names)))

    def _factory(self):
        return _load(self.step, f"controller {self.name}") if isinstance(self.step, str) \
            else self.step

    def make_step(self, coeffs, actuator=None, soi_initial: float = -5.0, **keywords):
        """Build a fresh step (:attr:`step` with these arguments)."""
        kwargs = {} if actuator is None else {"actuator": actuator}
        return self._factory()(coeffs, soi_initial=soi_initial, **kwargs, **keywords)

    def takes(self, keyword: str) -> bool:
        """Return whether its step accepts the keyword argument ``keyword`` (or ``**kwargs``).

        A step that takes ``geometry`` gets the nominal geometry of the run's engine file.
        """
        try:
            params = inspect.signature(self._factory()).parameters.values()
        except (TypeError, ValueError):
            return False
        return any(p.name == keyword and p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)
                   or p.kind == p.VAR_KEYWORD for p in params)


_EXTRA: dict[str, Controller] = {}
_LOADED: dict[str, Controller] = {}


def _builtin() -> dict[str, str]:
    from dualfuel_ros.control.builtin import BUILTIN
    return dict(BUILTIN)


@functools.lru_cache(maxsize=1)
def _entry_points() -> dict[str, str]:
    """Name -> ``module:attribute`` of every installed entry point of :data:`GROUP` (cached)."""
    out = {}
    for ep in entry_points(group=GROUP):
        if ep.name in out and out[ep.name] != ep.value:
            raise RegistryError(f"controller {ep.name!r} is registered twice: {out[ep.name]!r} "
                                f"and {ep.value!r} (entry points {GROUP})")
        out[ep.name] = ep.value
    return out


def _targets() -> dict[str, str | Controller]:
    """Every registered name -> its entry point (or descriptor): built-ins first, in order.

    The built-ins are the package's own entry points; a source checkout whose metadata is older
    than :mod:`dualfuel_ros.control.builtin` still has them.
    """
    builtin = _builtin()
    installed = _entry_points()
    for name, target in installed.items():
        if name in builtin and target != builtin[name]:
            raise RegistryError(f"controller {name!r}: entry point {target!r} of {GROUP} takes "
                                f"the name of the built-in {builtin[name]!r}; choose another")
    out: dict[str, str | Controller] = dict(builtin)
    out.update({n: installed[n] for n in sorted(installed) if n not in builtin})
    out.update({n: c for n, c in _EXTRA.items() if n not in out})
    return out


def names() -> tuple[str, ...]:
    """Return every registered controller's name: the built-ins first, then the others A-Z.

    Reads the entry points' names only (no controller module is imported).
    """
    return tuple(_targets())


def builtin_names() -> tuple[str, ...]:
    """Return the package's own controllers (what ``controllers: all`` means)."""
    return tuple(_builtin())


def get(name: str) -> Controller:
    """Return the descriptor registered as ``name``.

    Raises
    ------
    RegistryError
        ``name`` is not registered, or its entry point does not give a valid descriptor.
    """
    if name in _LOADED:
        return _LOADED[name]
    targets = _targets()
    if name not in targets:
        raise RegistryError(f"controller {name!r} is not registered; known: "
                            f"{', '.join(targets)} (a plug-in registers through the entry-point "
                            f"group {GROUP})")
    target = targets[name]
    obj = target if isinstance(target, Controller) else _load(target, f"controller {name!r}")
    if inspect.isfunction(obj):  # a factory of the descriptor
        try:
            obj = obj()
        except Exception as exc:  # a plug-in's own error, reported in one line
            raise RegistryError(f"controller {name!r}: {target} failed: {exc}") from None
    controller = validate(obj, name)
    _LOADED[name] = controller
    return controller


def controllers(which=None) -> list[Controller]:
    """Return the descriptors of ``which`` (default: every registered one), in registry order."""
    wanted = names() if which is None else tuple(which)
    order = {n: i for i, n in enumerate(names())}
    return [get(n) for n in sorted(wanted, key=lambda n: order.get(n, len(order)))]


def validate(obj, name: str = "") -> Controller:
    """Check a descriptor; return it, or raise :class:`RegistryError` naming the problem."""
    where = f"controller {name or getattr(obj, 'name', '?')!r}"
    if not isinstance(obj, Controller):
        raise RegistryError(f"{where}: the entry point gives {type(obj).__name__}, not a "
                            "dualfuel_ros.control.registry.Controller")
    if not NAME.match(obj.name):
        raise RegistryError(f"{where}: name {obj.name!r} must be lowercase letters, digits "
                            "and _, starting with a letter")
    if name and obj.name != name:
        raise RegistryError(f"{where}: the entry point is named {name!r} but the descriptor "
                            f"{obj.name!r}")
    if not (callable(obj.step) or isinstance(obj.step, str)):
        raise RegistryError(f"{where}: step must be a callable or 'module:attribute'")
    keys = [obj.trace_key(t) for t in obj.traces]
    clash = sorted((set(keys) & RESERVED_TRACES) | {k for k in keys if keys.count(k) > 1}
                   | {k for k in keys if k.startswith("soi_")})
    if clash:
        raise RegistryError(f"{where}: trace key {clash[0]!r} is taken (plant, bench or another "
                            "trace)")
    params = [p.name for p in obj.parameters]
    for p in obj.parameters:
        if not isinstance(p.default, (bool, int, float, str)):
            raise RegistryError(f"{where}: parameter {p.name!r}: default must be a number, "
                                "bool or string")
    if len(set(params)) != len(params):
        raise RegistryError(f"{where}: a parameter is declared twice")
    return obj


def all_trace_topics(which=None) -> dict[str, str]:
    """Return trace key -> topic of the controllers ``which`` (default all), without clashes."""
    out: dict[str, str] = {}
    for c in controllers(which):
        for key, topic in c.trace_topics().items():
            if key in out:
                raise RegistryError(f"controller {c.name!r}: trace key {key!r} is also another "
                                    "controller's")
            out[key] = topic
    return out


def register(controller: Controller) -> None:
    """Add ``controller`` in this process (a notebook, a test); installed ones use entry points."""
    validate(controller)
    if controller.name in names():
        raise RegistryError(f"controller {controller.name!r} is already registered")
    _EXTRA[controller.name] = controller


def unregister(name: str) -> None:
    """Remove a controller added with :func:`register`."""
    _EXTRA.pop(name, None)
    _LOADED.pop(name, None)
