"""The ECU's characteristics: the calibration values an engineer may change while it runs.

One table, :data:`CHARACTERISTICS` (name -> :class:`Characteristic`), is what every writer
(the XCP slave, the Foxglove server, ``ros2 topic pub``) and every owner (the node that applies
a value) reads; the A2L file lists it as CHARACTERISTICs with these limits. A write travels as a
calibration event on the topic ``ecu/calibration`` (std_msgs/String holding the JSON of
:func:`event_text`, e.g. ``{"name": "CA50_ref_offset", "value": 2.0, "source": "xcp"}``); the
characteristic's owner checks it with :func:`validate` (:func:`parse_event`), keeps it pending
and applies it from its next cycle (:class:`CalibrationState`).

No ROS here: the loop without DDS (``sim.loop.run_loop``) applies the same events.
Other parameters of the nodes are not characteristics: they stay read-only.

Adding a characteristic: one :class:`Characteristic` in :data:`CHARACTERISTICS`, with the node
that applies it as ``owner``; that node creates a ``nodes.common.CalibrationInput`` for it.
"""

from __future__ import annotations

import json
import math
import numbers
from dataclasses import dataclass, field

from dualfuel_ros.engine.limits import DEFAULT_LIMITS, LIMIT_NAMES, LIMIT_RANGES, LIMIT_UNITS


@dataclass(frozen=True)
class Characteristic:
    """One calibratable scalar of the ECU (an A2L CHARACTERISTIC of type VALUE, FLOAT64_IEEE).

    ``lower`` ... ``upper`` is the range a write must lie in (inclusive; the A2L's limits),
    ``default`` the value at start, ``owner`` the graph node that applies it (its executable
    name), ``writable`` False for a value shown but not calibratable (a write is refused as
    write-protected).
    """

    name: str
    unit: str
    lower: float
    upper: float
    default: float
    description: str
    owner: str = "test_bench"
    writable: bool = True

    def __post_init__(self):
        if not (math.isfinite(self.lower) and math.isfinite(self.upper)
                and self.lower <= self.default <= self.upper):
            raise ValueError(f"characteristic {self.name}: default {self.default} not in "
                             f"[{self.lower}, {self.upper}]")


CHARACTERISTICS: dict[str, Characteristic] = {c.name: c for c in (
    Characteristic(
        "CA50_ref_offset", "CAD", -5.0, 5.0, 0.0,
        "offset added to the test bench's reference CA50 for every controller; the sum is "
        "/control/ca50_ref", owner="test_bench"),
    Characteristic(
        "combined_map_freeze", "-", 0.0, 1.0, 0.0,
        "combined controller: 1 = its model-error map is applied but learns nothing, 0 = it "
        "learns (ModelErrorMap.frozen)", owner="combined_controller"),
    Characteristic(
        "combined_map_reset", "-", 0.0, 1.0, 0.0,
        "combined controller: a write of 1 forgets its learned model-error map (the offset "
        "applied stays, the filter takes it); 0 does nothing", owner="combined_controller"),
    Characteristic(
        "combined_map_rate", "-", 0.0, 1.0, 0.1,
        "combined controller: share of the filter's local model-error estimate moved into the "
        "map per cycle (node parameter map_rate; 0 = no map)", owner="combined_controller",
        writable=False),
    Characteristic(
        "combined_map_limit", "CAD", 0.0, 50.0, 3.0,
        "combined controller: bound of each cell of the model-error map (node parameter "
        "map_limit)", owner="combined_controller", writable=False),
    Characteristic(
        "combined_input_gain", "-", 0.001, 1.0, 0.2,
        "combined controller: smoothing gain of a measured input inside its noise band (node "
        "parameter input_gain)", owner="combined_controller", writable=False),
    Characteristic(
        "combined_input_gate", "-", 0.0, 100.0, 4.0,
        "combined controller: noise band of a measured input in its noise SDs; a move beyond "
        "it is operating-point motion (node parameter input_gate)", owner="combined_controller",
        writable=False),
    # the engine's limits (engine.limits): node parameters limits.* of the plant (watched on
    # /diagnostics) and of the controllers (their limit supervisor), read at start: shown here,
    # not calibratable while running
    *(Characteristic(
        f"limit_{name}", LIMIT_UNITS[name], *LIMIT_RANGES[name], DEFAULT_LIMITS[name],
        f"engine limit on the cycle's {name.replace('_', ' ')} (a case's limits: key, the "
        "nodes' limits.* parameters); the limit supervisor bounds CA50 by it",
        owner="plant", writable=False) for name in LIMIT_NAMES),
)}
"""Every characteristic of the ECU, by name (the A2L's CHARACTERISTIC names)."""


def validate(name: str, value) -> float:
    """Check a write of ``value`` to characteristic ``name``; return it as a float.

    Parameters
    ----------
    name : str
        A key of :data:`CHARACTERISTICS`.
    value : float
        The value to write, in the characteristic's unit.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    ValueError
        With a one-line message: unknown name, not writable, not a finite number, or out of
        range [lower, upper].

    >>> validate("CA50_ref_offset", 2)
    2.0
    >>> validate("CA50_ref_offset", 7.5)
    Traceback (most recent call last):
    ...
    ValueError: CA50_ref_offset = 7.5 CAD is out of range [-5, 5] CAD
    """
    c = CHARACTERISTICS.get(name) if isinstance(name, str) else None
    if c is None:
        raise ValueError(f"unknown characteristic {name!r} (known: "
                         f"{', '.join(sorted(CHARACTERISTICS))})")
    if not c.writable:
        raise ValueError(f"characteristic {name} is not writable")
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}: value {value!r} is not a number")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name}: value {value} is not finite")
    if not c.lower <= value <= c.upper:
        raise ValueError(f"{name} = {value:g} {c.unit} is out of range "
                         f"[{c.lower:g}, {c.upper:g}] {c.unit}")
    return value


def defaults() -> dict[str, float]:
    """Return every characteristic's default value, by name."""
    return {n: c.default for n, c in CHARACTERISTICS.items()}


@dataclass(frozen=True)
class CalibrationEvent:
    """One calibration write: characteristic ``name`` set to ``value`` by ``source``."""

    name: str
    value: float
    source: str = ""


MAX_EVENT_CHARS = 4096
"""Longest calibration event text accepted (a longer one is refused unparsed)."""


def event_text(name: str, value: float, source: str) -> str:
    """Return the JSON text of a calibration event (the ``data`` of the std_msgs/String).

    >>> event_text("CA50_ref_offset", 2.0, "xcp")
    '{"name": "CA50_ref_offset", "value": 2.0, "source": "xcp"}'
    """
    return json.dumps({"name": name, "value": float(value), "source": str(source)})


def parse_event(text: str) -> CalibrationEvent:
    """Parse and check the JSON text of a calibration event.

    Raises
    ------
    ValueError
        With a one-line message: not JSON, not an object with ``name`` and ``value``, or a
        write :func:`validate` refuses.

    >>> parse_event('{"name": "CA50_ref_offset", "value": -1, "source": "foxglove"}')
    CalibrationEvent(name='CA50_ref_offset', value=-1.0, source='foxglove')
    """
    if not isinstance(text, str) or len(text) > MAX_EVENT_CHARS:
        raise ValueError(f"calibration event is not a JSON text of at most {MAX_EVENT_CHARS} "
                         "characters")
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(f"calibration event is not JSON ({exc})") from None
    if not isinstance(doc, dict) or "name" not in doc or "value" not in doc:
        raise ValueError('calibration event must be a JSON object {"name": ..., "value": ..., '
                         '"source": ...}')
    source = doc.get("source", "")
    return CalibrationEvent(doc["name"] if isinstance(doc["name"], str) else repr(doc["name"]),
                            validate(doc["name"], doc["value"]),
                            source if isinstance(source, str) else repr(source))


@dataclass
class CalibrationState:
    """The current values of the characteristics one owner applies, and the pending writes.

    A write (:meth:`submit`) is checked at once and becomes effective at the owner's next
    cycle (:meth:`apply`, called at the start of a cycle), so that a cycle never sees a value
    change half-way.

    >>> s = CalibrationState(["CA50_ref_offset"])
    >>> s.submit(CalibrationEvent("CA50_ref_offset", 2.0, "xcp")); s["CA50_ref_offset"]
    0.0
    >>> [e.value for e in s.apply()], s["CA50_ref_offset"]
    ([2.0], 2.0)
    """

    names: list
    values: dict = field(default_factory=dict)
    pending: list = field(default_factory=list)

    def __post_init__(self):
        unknown = [n for n in self.names if n not in CHARACTERISTICS]
        if unknown:
            raise ValueError(f"unknown characteristic {unknown[0]!r}")
        self.values = {n: CHARACTERISTICS[n].default for n in self.names}

    def owns(self, name: str) -> bool:
        """Return whether this state applies characteristic ``name``."""
        return name in self.values

    def submit(self, event: CalibrationEvent) -> None:
        """Queue a checked write for the next cycle (ValueError for a name not owned here)."""
        if not self.owns(event.name):
            raise ValueError(f"characteristic {event.name} is not applied here")
        self.pending.append(CalibrationEvent(event.name, validate(event.name, event.value),
                                             event.source))

    def apply(self) -> list[CalibrationEvent]:
        """Make the pending writes effective (in order of arrival); return them."""
        done, self.pending = self.pending, []
        for event in done:
            self.values[event.name] = event.value
        return done

    def __getitem__(self, name: str) -> float:
        return self.values[name]
