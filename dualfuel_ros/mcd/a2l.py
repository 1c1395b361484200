"""The ECU's memory map and its A2L description (ASAM MCD-2 MC 1.7) for XCP tools.

The map is generated, never hand-written: every per-cycle Float64 topic of the graph
(:mod:`dualfuel_ros.nodes.topics`, the controllers' outputs among them) is a MEASUREMENT
(FLOAT64_IEEE, 8 bytes, Intel byte order) at a fixed ECU_ADDRESS, and every characteristic of
:data:`dualfuel_ros.control.characteristics.CHARACTERISTICS` a CHARACTERISTIC (VALUE,
FLOAT64_IEEE) with its limits. The XCP slave (:mod:`dualfuel_ros.mcd.xcp`) serves the same map, so
an XCP master reading the A2L finds each value where the slave keeps it.

Addresses (byte granularity, address extension 0):

- ``0x00010000 + 8 i``: engine-wide measurement i (:data:`WIDE_SIGNALS`, then the engine-wide
  ones of :data:`LIMIT_SIGNALS` and :func:`other_signals`);
- ``0x00010000 + 0x1000 c + 8 i``: cylinder c's measurement i, c = 1 ... N
  (:data:`CYLINDER_SIGNALS`, then each registered controller's SOI and traces in registry
  order, :func:`controller_signals`, then the other per-cylinder ones; with one cylinder they
  sit at c = 1 too, without the ``_cyl1`` suffix);
- ``0x00020000 + 8 j``: characteristic j (table order);
- ``0x00030000``: the EPK string (MOD_PAR ``ADDR_EPK``), then the GET_ID strings.

An address never depends on which controllers a run starts: a measurement of a controller not
running reads NaN. The values are those of one engine cycle (the k-th message of each topic,
``Cycle`` = k), updated when the cycle is complete. Event channels (IF_DATA XCP ``EVENT``):
channel 0 ``cycle``, one per engine cycle (when its last firing is complete); with N > 1
channels 1 ... N ``cyl<i>``, one per firing of cylinder i. DAQ timestamps are the simulated
time of the cycle's start, in µs.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from dualfuel_ros.control.characteristics import CHARACTERISTICS
from dualfuel_ros.nodes import topics as T

MEASUREMENT_BASE = 0x00010000
CYLINDER_STRIDE = 0x1000
CHARACTERISTIC_BASE = 0x00020000
INFO_BASE = 0x00030000
INFO_SIZE = 0x400

MAX_CTO = 252
"""Largest command/response packet, bytes (XCP on TCP allows 255; a multiple of 4 here)."""
MAX_DTO = 1024
"""Largest DAQ packet, bytes."""
MAX_ODT_ENTRY_SIZE = 8
"""Largest ODT entry, bytes (one FLOAT64)."""

EPK = "dualfuel_ros ECU map 1"
"""The ECU's program identifier (MOD_PAR EPK), readable at ADDR_EPK."""


@dataclass(frozen=True)
class Signal:
    """One measurement: A2L name, topic (relative), unit, limits and description."""

    name: str
    topic: str
    unit: str
    lower: float
    upper: float
    description: str


def _s(name, topic, unit, lower, upper, description):
    return Signal(name, topic, unit, float(lower), float(upper), description)


WIDE_SIGNALS = (
    _s("Time", T.CLOCK, "s", 0, 1e7, "simulated time of the cycle's start (/clock)"),
    _s("Cycle", T.CLOCK, "-", 0, 1e9, "index k of the cycle the values belong to (0 = first)"),
    _s("Speed", T.SPEED, "rpm", 0, 5000, "engine speed N"),
    _s("phi_ng", T.PHI_NG, "-", 0, 2, "natural-gas equivalence ratio (Eqn 5)"),
    _s("phi_di", T.PHI_DI, "-", 0, 2, "diesel equivalence ratio (Eqn 6)"),
    _s("O2_ambient", T.O2_AMBIENT, "-", 0, 1, "measured O2 mass fraction of the ambient air"),
    _s("O2_intake", T.O2_INTAKE, "-", 0, 1, "measured O2 mass fraction of the intake charge"),
    _s("O2_exhaust", T.O2_EXHAUST, "-", 0, 1, "measured O2 mass fraction of the exhaust"),
    _s("EGR_true", T.EGR, "-", 0, 1, "EGR fraction of the trapped charge (simulation only)"),
    _s("EGR_estimate", T.EGR_ESTIMATE, "-", 0, 1, "EGR estimate of Eqn 69"),
    _s("CA50_ref", T.CA50_REF, "CAD", -360, 360,
       "reference CA50 (the case's plus CA50_ref_offset), CAD aTDC"),
    _s("demand_speed", T.DEMAND["speed"], "rpm", 0, 5000, "test bench: demanded speed"),
    _s("demand_p_im", T.DEMAND["p_im"], "bar", 0, 20,
       "test bench: demanded intake-manifold pressure, absolute"),
    _s("demand_t_im", T.DEMAND["t_im"], "K", 0, 1000,
       "test bench: demanded intake-manifold temperature"),
    _s("demand_phi_di", T.DEMAND["phi_di"], "-", 0, 2, "test bench: demanded phi_di"),
    _s("demand_phi_ng", T.DEMAND["phi_ng"], "-", 0, 2, "test bench: demanded phi_ng"),
    _s("demand_egr", T.DEMAND["egr"], "-", 0, 1, "test bench: EGR valve command"),
)
"""Engine-wide measurements (one each whatever the number of cylinders)."""

ANALYZER_ESTIMATE_INFO = {
    "compression_ratio_estimate": ("-", "compression ratio estimated from the motored cycles"),
    "tdc_offset_estimate": ("CAD", "encoder zero minus true TDC, estimated from the motored "
                                   "cycles"),
    "heat_loss_scale": ("-", "multiplier on the Hohenberg heat loss fitted on motored cycles"),
    "gamma_offset": ("-", "offset on the analysis' gamma of the unburned charge fitted on "
                          "motored cycles"),
    "polytropic_index": ("-", "polytropic index of the pegged compression"),
    "peg_offset": ("bar", "this cycle's pegging offset subtracted from the measured trace"),
}
"""Unit and meaning of the combustion analyzer's estimates (topics.ANALYZER_ESTIMATES)."""

CYLINDER_SIGNALS = (
    _s("CA50_measured", T.CA50_MEASURED, "CAD", -360, 360,
       "CA50 as the in-cylinder sensor (or the combustion analyzer) reports it, CAD aTDC"),
    _s("CA50_true", T.CA50, "CAD", -360, 360,
       "crank angle of 50 % heat release (simulation only), CAD aTDC"),
    _s("SOC", T.SOC, "CAD", -360, 360, "start of combustion (simulation only), CAD aTDC"),
    _s("IMEP", T.IMEP, "bar", -100, 1000, "gross closed-cycle IMEP"),
    _s("P_IVC", T.P_IVC, "bar", 0, 100, "measured cylinder pressure at IVC, absolute"),
    _s("T_IVC", T.T_IVC, "K", 0, 2000, "measured charge temperature at IVC"),
    _s("x_r", T.X_R, "-", 0, 1, "residual-gas fraction (simulation only)"),
    _s("SOI_cmd", T.SOI_CMD, "CAD", -360, 360, "SOI command the injector receives, CAD aTDC"),
    _s("SOI_applied", T.SOI_APPLIED, "CAD", -360, 360,
       "SOI the injector used (window, 0.1 CAD resolution, late commands), CAD aTDC"),
    *(_s(f"analyzer_{k}", t, {"imep": "bar", "p_max": "bar", "dp_max": "bar/CAD"}.get(k, "CAD"),
         -1e6, 1e6, f"combustion analyzer: {k}") for k, t in T.COMBUSTION.items()),
    *(_s(f"analyzer_{k}", t, ANALYZER_ESTIMATE_INFO.get(k, ("-", k))[0], -1e6, 1e6,
         f"combustion analyzer: {ANALYZER_ESTIMATE_INFO.get(k, ('-', k))[1]}")
      for k, t in T.ANALYZER_ESTIMATES.items()),
)
"""Per-cylinder measurements of the plant and the analyzer (``<name>_cyl<i>`` with N > 1
cylinders); each controller's follow them (:func:`controller_signals`)."""


def controller_signals(names=None) -> tuple:
    """Return the measurements of the registered controllers ``names`` (default: all).

    From the controller registry: ``SOI_<name>`` (its SOI, CAD aTDC) and ``<trace>_<name>`` for
    each trace it publishes (unit CAD when its description says so), per cylinder.
    """
    from dualfuel_ros.control import registry
    out = []
    for c in registry.controllers(names):
        out.append(_s(f"SOI_{c.name}", c.topic(), "CAD", -360, 360,
                      f"{c.name} controller: SOI command, CAD aTDC"
                      + (f" ({c.description})" if c.description else "")))
        for t in c.traces:
            unit = "CAD" if re.search(r"\bCAD\b", t.description) else "-"
            out.append(_s(f"{t.name}_{c.name}", c.topic(t.name), unit, -1e6, 1e6,
                          f"{c.name} controller: {t.description or t.name}"))
    return tuple(out)


LIMIT_SIGNALS = (
    _s("p_max", "engine/p_max", "bar", 0, 1000,
       "true peak cylinder pressure of the cycle (simulation only)"),
    _s("dp_max", "engine/dp_max", "bar/CAD", -1e6, 1e6,
       "true largest pressure-rise rate of the cycle (simulation only)"),
    _s("ringing_intensity", "engine/ringing_intensity", "MW/m^2", 0, 1e6,
       "ringing intensity of the cycle (Eng 2002; simulation only)"),
    _s("CA50_limit", "control/ca50_limit", "CAD", -360, 360,
       "limit supervisor: earliest CA50 the engine's limits allow now, CAD aTDC"),
)
"""The engine-limit quantities (placed engine-wide or per cylinder as
:func:`dualfuel_ros.nodes.topics.is_per_cylinder` says; NaN while nothing publishes them)."""


def _float_topics() -> list[str]:
    from dualfuel_ros.control import registry
    types = T.graph_types(1, registry.names())
    return [t for t, kind in types.items() if kind == "std_msgs/msg/Float64"]


def other_signals(known=()) -> tuple:
    """Return a measurement for each Float64 topic of the graph that no table here names.

    Named after the topic (``engine/x`` -> ``engine_x``), without a unit: a topic added to
    :mod:`dualfuel_ros.nodes.topics` is measurable (and exported) at once; an entry in the
    tables above gives it its unit and meaning.
    """
    known = set(known) or {s.topic for s in (*WIDE_SIGNALS, *CYLINDER_SIGNALS, *LIMIT_SIGNALS,
                                             *controller_signals())}
    return tuple(_s(re.sub(r"\W", "_", t.strip("/")), t, "", -1e308, 1e308, f"topic {t}")
                 for t in _float_topics() if t not in known)


def signals(controllers=None) -> tuple:
    """Return every measurement's :class:`Signal`: the tables', controllers', the others."""
    named = (*WIDE_SIGNALS, *CYLINDER_SIGNALS, *LIMIT_SIGNALS, *controller_signals(controllers))
    return named + other_signals({s.topic for s in named} | {
        s.topic for s in controller_signals()})


@dataclass(frozen=True)
class Measurement:
    """One MEASUREMENT of the map: the signal, its cylinder (0 = engine-wide) and address."""

    name: str
    signal: Signal
    cylinder: int
    address: int
    topic: str
    """The topic the value comes from, relative (``cyl2/engine/ca50``)."""


@dataclass(frozen=True)
class CharacteristicEntry:
    """One CHARACTERISTIC of the map: its table entry and address."""

    name: str
    address: int

    @property
    def spec(self):
        """The :class:`~dualfuel_ros.control.characteristics.Characteristic`."""
        return CHARACTERISTICS[self.name]


@dataclass(frozen=True)
class EcuMap:
    """The memory map of the ECU for ``cylinders`` cylinders (see the module docstring)."""

    cylinders: int
    measurements: tuple
    characteristics: tuple
    events: tuple
    """``(number, name)`` of each event channel."""

    def measurement(self, name: str) -> Measurement:
        """Return the measurement called ``name`` (KeyError if there is none)."""
        for m in self.measurements:
            if m.name == name:
                return m
        raise KeyError(name)

    def characteristic(self, name: str) -> CharacteristicEntry:
        """Return the characteristic called ``name`` (KeyError if there is none)."""
        for c in self.characteristics:
            if c.name == name:
                return c
        raise KeyError(name)

    def cylinder_event(self, cylinder: int) -> int:
        """Return the event channel of a firing of ``cylinder`` (0, the cycle's, for N = 1)."""
        return cylinder if self.cylinders > 1 else 0


def ecu_map(cylinders: int = 1, controllers=None) -> EcuMap:
    """Return the memory map of an ECU of ``cylinders`` cylinders (1 ... 6).

    ``controllers``: the registered controllers whose measurements it has (default: every
    registered one, so that the built-ins' addresses never depend on the run).
    """
    if not 1 <= int(cylinders) <= 6:
        raise ValueError(f"cylinders={cylinders}: must be 1 ... 6")
    cylinders = int(cylinders)
    extra = LIMIT_SIGNALS + other_signals()
    wide = WIDE_SIGNALS + tuple(s for s in extra if not T.is_per_cylinder(s.topic))
    out = [Measurement(s.name, s, 0, MEASUREMENT_BASE + 8 * i, s.topic)
           for i, s in enumerate(wide)]
    per = CYLINDER_SIGNALS + controller_signals(controllers) + tuple(
        s for s in extra if T.is_per_cylinder(s.topic))
    if 8 * len(per) > CYLINDER_STRIDE:
        raise ValueError(f"{len(per)} measurements per cylinder do not fit in "
                         f"{CYLINDER_STRIDE} bytes")
    for c in range(1, cylinders + 1):
        for i, s in enumerate(per):
            name = s.name if cylinders == 1 else f"{s.name}_cyl{c}"
            out.append(Measurement(name, s, c, MEASUREMENT_BASE + CYLINDER_STRIDE * c + 8 * i,
                                   T.in_cylinder(s.topic, c, cylinders)))
    chars = tuple(CharacteristicEntry(n, CHARACTERISTIC_BASE + 8 * j)
                  for j, n in enumerate(CHARACTERISTICS))
    events = ((0, "cycle"),) + tuple((c, f"cyl{c}") for c in range(1, cylinders + 1)
                                     if cylinders > 1)
    return EcuMap(cylinders, tuple(out), chars, events)


def _hex(n: int) -> str:
    return f"0x{n:08X}"


def _text(s: str) -> str:
    """Return ``s`` as the contents of an A2L string literal (quotes, backslashes escaped)."""
    return s.replace("\\", "\\\\").replace('"', '\\"')


def _num(x: float) -> str:
    if math.isinf(x):
        return "1e308" if x > 0 else "-1e308"
    return f"{x:.10g}"


A2ML = """    /begin A2ML
      struct Protocol_Layer {
        uint; uint; uint; uint; uint; uint; uint; uint;
        uchar; uint;
        enum { "BYTE_ORDER_MSB_LAST" = 0, "BYTE_ORDER_MSB_FIRST" = 1 };
        enum { "ADDRESS_GRANULARITY_BYTE" = 1, "ADDRESS_GRANULARITY_WORD" = 2,
               "ADDRESS_GRANULARITY_DWORD" = 4 };
        taggedstruct {
          ("OPTIONAL_CMD" enum {
            "GET_COMM_MODE_INFO" = 0xFB, "GET_ID" = 0xFA, "SET_MTA" = 0xF6, "UPLOAD" = 0xF5,
            "SHORT_UPLOAD" = 0xF4, "DOWNLOAD" = 0xF0, "DOWNLOAD_NEXT" = 0xEF,
            "SET_DAQ_PTR" = 0xE2, "WRITE_DAQ" = 0xE1, "SET_DAQ_LIST_MODE" = 0xE0,
            "GET_DAQ_LIST_MODE" = 0xDF, "START_STOP_DAQ_LIST" = 0xDE,
            "START_STOP_SYNCH" = 0xDD, "GET_DAQ_CLOCK" = 0xDC,
            "GET_DAQ_PROCESSOR_INFO" = 0xDA, "GET_DAQ_RESOLUTION_INFO" = 0xD9,
            "GET_DAQ_EVENT_INFO" = 0xD7, "FREE_DAQ" = 0xD6, "ALLOC_DAQ" = 0xD5,
            "ALLOC_ODT" = 0xD4, "ALLOC_ODT_ENTRY" = 0xD3
          })*;
          "COMMUNICATION_MODE_SUPPORTED" taggedunion {
            "BLOCK" taggedstruct { "SLAVE"; "MASTER" struct { uchar; uchar; }; };
            "INTERLEAVED" uchar;
          };
        };
      };
      struct Daq {
        enum { "STATIC" = 0, "DYNAMIC" = 1 };
        uint; uint; uchar;
        enum { "OPTIMISATION_TYPE_DEFAULT" = 0, "OPTIMISATION_TYPE_ODT_TYPE_16" = 1,
               "OPTIMISATION_TYPE_ODT_TYPE_32" = 2, "OPTIMISATION_TYPE_ODT_TYPE_64" = 3,
               "OPTIMISATION_TYPE_ODT_TYPE_ALIGNMENT" = 4,
               "OPTIMISATION_TYPE_MAX_ENTRY_SIZE" = 5 };
        enum { "ADDRESS_EXTENSION_FREE" = 0, "ADDRESS_EXTENSION_ODT" = 1,
               "ADDRESS_EXTENSION_DAQ" = 3 };
        enum { "IDENTIFICATION_FIELD_TYPE_ABSOLUTE" = 0,
               "IDENTIFICATION_FIELD_TYPE_RELATIVE_BYTE" = 1,
               "IDENTIFICATION_FIELD_TYPE_RELATIVE_WORD" = 2,
               "IDENTIFICATION_FIELD_TYPE_RELATIVE_WORD_ALIGNED" = 3 };
        enum { "GRANULARITY_ODT_ENTRY_SIZE_DAQ_BYTE" = 1,
               "GRANULARITY_ODT_ENTRY_SIZE_DAQ_WORD" = 2,
               "GRANULARITY_ODT_ENTRY_SIZE_DAQ_DWORD" = 4,
               "GRANULARITY_ODT_ENTRY_SIZE_DAQ_DLONG" = 8 };
        uchar;
        enum { "NO_OVERLOAD_INDICATION" = 0, "OVERLOAD_INDICATION_PID" = 1,
               "OVERLOAD_INDICATION_EVENT" = 2 };
        taggedstruct {
          "PRESCALER_SUPPORTED";
          block "TIMESTAMP_SUPPORTED" struct {
            uint;
            enum { "NO_TIME_STAMP" = 0, "SIZE_BYTE" = 1, "SIZE_WORD" = 2, "SIZE_DWORD" = 4 };
            enum { "UNIT_1NS" = 0, "UNIT_10NS" = 1, "UNIT_100NS" = 2, "UNIT_1US" = 3,
                   "UNIT_10US" = 4, "UNIT_100US" = 5, "UNIT_1MS" = 6, "UNIT_10MS" = 7,
                   "UNIT_100MS" = 8, "UNIT_1S" = 9 };
            taggedstruct { "TIMESTAMP_FIXED"; };
          };
          (block "EVENT" struct {
            char[101]; char[9]; uint;
            enum { "DAQ" = 1, "STIM" = 2, "DAQ_STIM" = 3 };
            uchar; uchar; uchar; uchar;
          })*;
        };
      };
      taggedunion Daq_Event {
        "FIXED_EVENT_LIST" taggedstruct { ("EVENT" uint)*; };
        "VARIABLE" taggedstruct {
          block "AVAILABLE_EVENT_LIST" taggedstruct { ("EVENT" uint)*; };
          block "DEFAULT_EVENT_LIST" taggedstruct { ("EVENT" uint)*; };
        };
      };
      struct TCP_IP_Parameters {
        uint; uint;
        taggedunion { "HOST_NAME" char[256]; "ADDRESS" char[15]; };
      };
      struct UDP_IP_Parameters {
        uint; uint;
        taggedunion { "HOST_NAME" char[256]; "ADDRESS" char[15]; };
      };
      block "IF_DATA" taggedunion if_data {
        "XCP" struct {
          taggedstruct {
            block "PROTOCOL_LAYER" struct Protocol_Layer;
            block "DAQ" struct Daq;
            block "DAQ_EVENT" taggedunion Daq_Event;
          };
          taggedstruct {
            block "XCP_ON_TCP_IP" struct {
              struct TCP_IP_Parameters;
              taggedstruct {
                block "PROTOCOL_LAYER" struct Protocol_Layer;
                block "DAQ" struct Daq;
              };
            };
            block "XCP_ON_UDP_IP" struct {
              struct UDP_IP_Parameters;
              taggedstruct {
                block "PROTOCOL_LAYER" struct Protocol_Layer;
                block "DAQ" struct Daq;
              };
            };
          };
        };
      };
    /end A2ML
"""
"""The A2ML (meta language) of the IF_DATA XCP blocks this file uses: a subset of ASAM's
XCP_common, XCP_on_TCP_IP and XCP_on_UDP_IP definitions."""

COMMANDS = ("GET_COMM_MODE_INFO", "GET_ID", "SET_MTA", "UPLOAD", "SHORT_UPLOAD", "DOWNLOAD",
            "DOWNLOAD_NEXT", "SET_DAQ_PTR", "WRITE_DAQ", "SET_DAQ_LIST_MODE", "GET_DAQ_LIST_MODE",
            "START_STOP_DAQ_LIST", "START_STOP_SYNCH", "GET_DAQ_CLOCK", "GET_DAQ_PROCESSOR_INFO",
            "GET_DAQ_RESOLUTION_INFO", "GET_DAQ_EVENT_INFO", "FREE_DAQ", "ALLOC_DAQ", "ALLOC_ODT",
            "ALLOC_ODT_ENTRY")
"""The optional XCP commands the slave implements (besides CONNECT, DISCONNECT, GET_STATUS
and SYNCH)."""

MAX_DAQ = 64
"""DAQ lists a master may allocate."""


def _compu_name(unit: str) -> str:
    slug = "".join(ch if ch.isalnum() else "_" for ch in unit).strip("_") or "none"
    return f"CM_{slug}"


def a2l_text(ecu: EcuMap, host: str = "127.0.0.1", port: int = 5555, name: str = "ecu") -> str:
    """Return the A2L file of ``ecu`` for an XCP slave at ``host``:``port`` (TCP and UDP).

    ``name`` is the A2L's name (what GET_ID type 1 returns; the file is ``<name>.a2l``).
    """
    units = sorted({m.signal.unit for m in ecu.measurements}
                   | {c.spec.unit for c in ecu.characteristics})
    events = "\n".join(
        f'          /begin EVENT "{"engine cycle" if n == 0 else f"firing of cylinder {n}"}" '
        f'"{ev[:8]}" {n} DAQ 255 0 0 0 /end EVENT' for n, ev in ecu.events)
    meas_hi = max(m.address for m in ecu.measurements) + 8
    lines = [
        "ASAP2_VERSION 1 71",
        '/begin PROJECT dualfuel_ros "dual-fuel combustion-phasing ECU (simulation)"',
        '  /begin HEADER "generated by dualfuel a2l from the controller and characteristic '
        'tables"',
        '    VERSION "1"',
        "  /end HEADER",
        '  /begin MODULE DUALFUEL_ECU '
        f'"combustion-phasing ECU, {ecu.cylinders} cylinder(s)"',
        A2ML.rstrip("\n"),
        '    /begin MOD_COMMON "Intel byte order, byte granularity"',
        "      BYTE_ORDER MSB_LAST",
        "      ALIGNMENT_BYTE 1",
        "      ALIGNMENT_WORD 1",
        "      ALIGNMENT_LONG 1",
        "      ALIGNMENT_FLOAT32_IEEE 1",
        "      ALIGNMENT_FLOAT64_IEEE 1",
        "    /end MOD_COMMON",
        "    /begin IF_DATA XCP",
        "      /begin PROTOCOL_LAYER",
        "        0x0104 1000 2000 0 0 0 0 0",
        f"        {MAX_CTO} {MAX_DTO} BYTE_ORDER_MSB_LAST ADDRESS_GRANULARITY_BYTE",
        *(f"        OPTIONAL_CMD {c}" for c in COMMANDS),
        "        COMMUNICATION_MODE_SUPPORTED BLOCK MASTER 255 0",
        "      /end PROTOCOL_LAYER",
        "      /begin DAQ",
        f"        DYNAMIC {MAX_DAQ} {len(ecu.events)} 0 OPTIMISATION_TYPE_DEFAULT "
        "ADDRESS_EXTENSION_FREE IDENTIFICATION_FIELD_TYPE_ABSOLUTE "
        f"GRANULARITY_ODT_ENTRY_SIZE_DAQ_BYTE {MAX_ODT_ENTRY_SIZE} NO_OVERLOAD_INDICATION",
        "        PRESCALER_SUPPORTED",
        "        /begin TIMESTAMP_SUPPORTED",
        "          1 SIZE_DWORD UNIT_1US",
        "        /end TIMESTAMP_SUPPORTED",
        events,
        "      /end DAQ",
        "      /begin XCP_ON_TCP_IP",
        f'        0x0100 {int(port)} ADDRESS "{_text(host)}"',
        "      /end XCP_ON_TCP_IP",
        "      /begin XCP_ON_UDP_IP",
        f'        0x0100 {int(port)} ADDRESS "{_text(host)}"',
        "      /end XCP_ON_UDP_IP",
        "    /end IF_DATA",
        '    /begin MOD_PAR "simulated ECU"',
        '      VERSION "1"',
        f"      ADDR_EPK {_hex(INFO_BASE)}",
        f'      EPK "{EPK}"',
        '      SUPPLIER "dualfuel_ros"',
        '      ECU "dualfuel_ros"',
        "      NO_OF_INTERFACES 1",
        f'      /begin MEMORY_SEGMENT Measurements "measurements (read only)" DATA RAM INTERN '
        f"{_hex(MEASUREMENT_BASE)} {_hex(meas_hi - MEASUREMENT_BASE)} -1 -1 -1 -1 -1",
        "      /end MEMORY_SEGMENT",
        f'      /begin MEMORY_SEGMENT Characteristics "calibration data" DATA RAM INTERN '
        f"{_hex(CHARACTERISTIC_BASE)} {_hex(8 * len(ecu.characteristics))} -1 -1 -1 -1 -1",
        "      /end MEMORY_SEGMENT",
        f'      /begin MEMORY_SEGMENT Info "EPK and identification strings" DATA ROM INTERN '
        f"{_hex(INFO_BASE)} {_hex(INFO_SIZE)} -1 -1 -1 -1 -1",
        "      /end MEMORY_SEGMENT",
        "    /end MOD_PAR",
        "    /begin RECORD_LAYOUT RL_FLOAT64",
        "      FNC_VALUES 1 FLOAT64_IEEE COLUMN_DIR DIRECT",
        "    /end RECORD_LAYOUT",
    ]
    for unit in units:
        lines += [f'    /begin COMPU_METHOD {_compu_name(unit)} "identity, unit {_text(unit)}"',
                  f'      RAT_FUNC "%.6" "{_text(unit)}"',
                  "      COEFFS 0 1 0 0 0 1",
                  "    /end COMPU_METHOD"]
    for m in ecu.measurements:
        s = m.signal
        event = 0 if m.cylinder == 0 else ecu.cylinder_event(m.cylinder)
        where = f" of cylinder {m.cylinder}" if ecu.cylinders > 1 and m.cylinder else ""
        lines += [f'    /begin MEASUREMENT {m.name} "{_text(s.description + where)}"',
                  f"      FLOAT64_IEEE {_compu_name(s.unit)} 0 0 {_num(s.lower)} {_num(s.upper)}",
                  f"      ECU_ADDRESS {_hex(m.address)}",
                  '      FORMAT "%.6"',
                  f'      PHYS_UNIT "{_text(s.unit)}"',
                  "      /begin IF_DATA XCP",
                  f"        /begin DAQ_EVENT FIXED_EVENT_LIST EVENT {event} /end DAQ_EVENT",
                  "      /end IF_DATA",
                  "    /end MEASUREMENT"]
    for c in ecu.characteristics:
        spec = c.spec
        lines += [f'    /begin CHARACTERISTIC {c.name} "{_text(spec.description)}"',
                  f"      VALUE {_hex(c.address)} RL_FLOAT64 0 {_compu_name(spec.unit)} "
                  f"{_num(spec.lower)} {_num(spec.upper)}",
                  f"      EXTENDED_LIMITS {_num(spec.lower)} {_num(spec.upper)}",
                  '      FORMAT "%.6"',
                  f'      PHYS_UNIT "{_text(spec.unit)}"',
                  *([] if spec.writable else ["      READ_ONLY"]),
                  "    /end CHARACTERISTIC"]
    groups = [("Measurements", "all measurements", [m.name for m in ecu.measurements], "MEAS"),
              ("Characteristics", "all characteristics", [c.name for c in ecu.characteristics],
               "CHAR")]
    for gname, text, names, kind in groups:
        ref = "REF_MEASUREMENT" if kind == "MEAS" else "REF_CHARACTERISTIC"
        lines += [f'    /begin GROUP {gname} "{text}"', "      ROOT", f"      /begin {ref}",
                  *(f"        {n}" for n in names), f"      /end {ref}", "    /end GROUP"]
    lines += ["  /end MODULE", "/end PROJECT", ""]
    return "\n".join(lines)


def write_a2l(path, cylinders: int = 1, host: str = "127.0.0.1", port: int = 5555) -> Path:
    """Write the A2L of a ``cylinders``-cylinder ECU served at ``host``:``port`` to ``path``.

    The A2L's name is the file's stem. Returns the path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(a2l_text(ecu_map(cylinders), host, port, name=path.stem))
    tmp.replace(path)  # a reader never sees half a file
    return path
