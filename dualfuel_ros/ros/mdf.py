"""Export a run's bag to MDF4 (ASAM MDF 4.1, written by asammdf) or CSV: ``dualfuel export``.

Every per-cycle Float64 topic of the bag becomes a channel named as the topic (``/engine/ca50``)
with its unit and a comment (meaning, A2L name: :func:`dualfuel_ros.mcd.a2l.signals`); the channels
of the topics with the same message stamps share a channel group whose master is the simulated
time in s (the bag's stamps: the /clock time of each message's cycle). The calibration events
(``/ecu/calibration``) become a channel group of their own (one channel per characteristic, a
sample at each write's stamp). Each cylinder-pressure trace topic (``/engine/cylinder_pressure``,
``..._measured``) is a channel group over crank angle: master ``crank_angle``, the engine's
crank angle since cycle 0's TDC, ``720 k + θ`` CAD (sync type angle), with the channels
``<topic>`` (bar), ``<topic>/theta`` (θ, CAD aTDC of the cycle) and ``<topic>/cycle`` (k).
The values are the bag's, bit for bit (NaN where the bag has NaN).
"""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import numpy as np

from dualfuel_ros.control.characteristics import CHARACTERISTICS
from dualfuel_ros.mcd import a2l
from dualfuel_ros.nodes import topics as T

TRACE_TOPICS = (T.CYLINDER_PRESSURE, T.CYLINDER_PRESSURE_MEASURED)
"""Float64MultiArray topics exported over crank angle (per cylinder too)."""

GRID = re.compile(r"linspace\(\s*([-+0-9.eE]+)\s*,\s*([-+0-9.eE]+)\s*,\s*(\d+)\s*\)")


class ExportError(ValueError):
    """The bag cannot be exported (missing, unreadable, no per-cycle topics)."""


def _relative(topic: str, namespace: str) -> str:
    """Return a bag's topic name relative to the graph's namespace (``engine/ca50``)."""
    ns = f"/{namespace.strip('/')}" if namespace.strip("/") else ""
    if ns and topic.startswith(ns + "/"):
        topic = topic[len(ns) + 1:]
    else:
        topic = topic.lstrip("/")
    return "/clock" if topic == "clock" else topic


def signal_info(topic: str, namespace: str = "") -> tuple[str, str]:
    """Return ``(unit, comment)`` of a bag's per-cycle topic (``("", topic)`` if unknown)."""
    rel = _relative(topic, namespace)
    m = re.fullmatch(r"cyl(\d+)/(.*)", rel)
    base, cyl = (m.group(2), int(m.group(1))) if m else (rel, 0)
    for s in a2l.signals():
        if s.topic.lstrip("/") == base.lstrip("/") and s.name != "Cycle":
            name = s.name if not cyl else f"{s.name}_cyl{cyl}"
            where = f", cylinder {cyl}" if cyl else ""
            return s.unit, f"{s.description}{where} (A2L MEASUREMENT {name}; topic {topic})"
    return "", f"topic {topic}"


def _is_bag(path: Path) -> bool:
    return path.is_dir() and (path / "metadata.yaml").is_file()


def find_bag(bag) -> Path:
    """Return the bag folder ``bag`` names: itself, or the one bag inside a run's ``bag/``.

    Raises
    ------
    ExportError
        Not a bag, or a folder of several bags (their names are listed).
    """
    path = Path(bag)
    if _is_bag(path):
        return path
    inner = sorted(p for p in path.iterdir() if _is_bag(p)) if path.is_dir() else []
    if len(inner) == 1:
        return inner[0]
    if inner:
        raise ExportError(f"{bag} holds {len(inner)} bags ({', '.join(p.name for p in inner)}): "
                          f"name one, e.g. {inner[0]}")
    raise ExportError(f"{bag}: not a bag folder (no metadata.yaml)")


def _read(bag):
    from dualfuel_ros.ros.bag import read_bag
    path = find_bag(bag)
    try:
        from rosbags.rosbag2 import Reader
        with Reader(path) as reader:
            types = {c.topic: c.msgtype for c in reader.connections}
        return read_bag(path), types
    except ExportError:
        raise
    except Exception as exc:  # rosbags raises its own types for a damaged bag
        raise ExportError(f"{bag}: cannot read the bag ({exc})") from None


def collect(bag, namespace: str = "") -> dict:
    """Read a bag into the export's arrays.

    Returns a dict with ``scalars`` {topic: (stamps_s, values)}, ``traces`` {topic: (stamps_s,
    theta, matrix)} and ``calibration`` {name: (stamps_s, values, sources)}.
    """
    data, types = _read(bag)
    scalars, traces, calibration = {}, {}, {}
    for topic, msgs in data.items():
        kind = types.get(topic, "")
        stamps = np.array([s for s, _ in msgs], dtype=np.int64) / 1e9
        rel = _relative(topic, namespace)
        base = re.sub(r"^cyl\d+/", "", rel)
        if kind == "std_msgs/msg/Float64":
            scalars[topic] = (stamps, np.array([m.data for _, m in msgs], dtype=np.float64))
        elif kind == "std_msgs/msg/Float64MultiArray" and base in TRACE_TOPICS:
            rows = [np.asarray(m.data, dtype=np.float64) for _, m in msgs]
            label = msgs[0][1].layout.dim[0].label if msgs and msgs[0][1].layout.dim else ""
            g = GRID.search(label)
            width = max((r.size for r in rows), default=0)
            theta = (np.linspace(float(g.group(1)), float(g.group(2)), int(g.group(3)))
                     if g and int(g.group(3)) == width else np.arange(width, dtype=np.float64))
            matrix = np.full((len(rows), width), np.nan)
            for i, r in enumerate(rows):
                matrix[i, :r.size] = r
            traces[topic] = (stamps, theta, matrix)
        elif kind == "std_msgs/msg/String" and base == T.CALIBRATION:
            for stamp, msg in zip(stamps, (m for _, m in msgs)):
                try:
                    doc = json.loads(msg.data)
                    name, value = str(doc["name"]), float(doc["value"])
                except (ValueError, KeyError, TypeError):
                    continue
                t, v, src = calibration.setdefault(name, ([], [], []))
                t.append(stamp)
                v.append(value)
                src.append(str(doc.get("source", "")))
    if not scalars:
        raise ExportError(f"{bag}: no per-cycle Float64 topic to export")
    return {"scalars": scalars, "traces": traces, "calibration": calibration}


def export_mdf4(bag, out, namespace: str = "", cylinders: int | None = None) -> dict:
    """Write the bag as an MDF4 file ``out`` (see the module docstring); return a summary.

    ``cylinders`` is accepted for symmetry with the CLI; the bag's topic names say it already.
    """
    from asammdf import MDF, Signal
    d = collect(bag, namespace)
    mdf = MDF(version="4.10")
    mdf.header.comment = f"dualfuel_ros run, bag {Path(bag)}; time = simulated time (s)"
    groups: dict[bytes, list] = {}
    for topic in sorted(d["scalars"]):
        stamps, values = d["scalars"][topic]
        groups.setdefault(stamps.tobytes(), []).append(topic)
    channels = 0
    for key, names in groups.items():
        stamps = d["scalars"][names[0]][0]
        signals = []
        for topic in names:
            unit, comment = signal_info(topic, namespace)
            signals.append(Signal(d["scalars"][topic][1], stamps, name=topic, unit=unit,
                                  comment=comment))
        mdf.append(signals, acq_name="per-cycle signals",
                   comment=f"one sample per engine cycle ({len(stamps)} cycles); "
                   "time = simulated time of the cycle, s")
        channels += len(signals)
    for name, (t, v, src) in sorted(d["calibration"].items()):
        spec = CHARACTERISTICS.get(name)
        mdf.append([Signal(np.array(v), np.array(t), name=f"calibration/{name}",
                           unit=spec.unit if spec else "",
                           comment=f"writes of characteristic {name} (sources: "
                           f"{', '.join(sorted(set(src)))}); effective from the next cycle")],
                   acq_name="calibration events", comment="/ecu/calibration")
        channels += 1
    for topic, (stamps, theta, matrix) in sorted(d["traces"].items()):
        n, w = matrix.shape
        if n == 0 or w == 0:
            continue
        cycle = np.repeat(np.arange(n, dtype=np.float64), w)
        angle = (cycle * 720.0 + np.tile(theta, n)).astype(np.float64)
        unit = "bar"
        mdf.append([Signal(matrix.reshape(-1), angle, name=topic, unit=unit,
                           comment=f"cylinder-pressure trace of each cycle ({topic}), bar"),
                    Signal(np.tile(theta, n), angle, name=f"{topic}/theta", unit="CAD",
                           comment="crank angle within the cycle, CAD aTDC"),
                    Signal(cycle, angle, name=f"{topic}/cycle", unit="-",
                           comment="engine cycle k (0 = first)"),
                    Signal(np.repeat(stamps, w), angle, name=f"{topic}/time", unit="s",
                           comment="simulated time of the cycle's start")],
                   acq_name="crank-angle traces",
                   comment=f"{topic} over crank angle: master = 720 k + theta, CAD")
        group = mdf.groups[-1]
        master = group.channels[0]
        master.name, master.unit, master.sync_type = "crank_angle", "CAD", 2
        master.comment = "engine crank angle since cycle 0's TDC: 720 k + theta, CAD"
        channels += 4
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    mdf.save(out, overwrite=True)
    mdf.close()
    cycles = max((len(v[0]) for v in d["scalars"].values()), default=0)
    return {"channels": channels, "cycles": cycles, "traces": len(d["traces"]), "file": str(out)}


def _cell(x: float) -> str:
    return "nan" if not math.isfinite(x) else repr(float(x))


def export_csv(bag, out, namespace: str = "", cylinders: int | None = None) -> dict:
    """Write the bag's per-cycle topics as CSV ``out`` (a row per cycle); return a summary.

    Columns: ``time [s]`` then ``<topic> [unit]``; the traces, if any, go to
    ``<out stem>_traces.csv`` (``topic, cycle, time [s], theta [CAD], p [bar]``, a row per
    sample).
    """
    d = collect(bag, namespace)
    names = sorted(d["scalars"])
    stamps = max((d["scalars"][n][0] for n in names), key=len)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time [s]"] + [f"{n} [{signal_info(n, namespace)[0] or '-'}]"
                                   for n in names])
        index = {n: {s: i for i, s in enumerate(d["scalars"][n][0])} for n in names}
        for k, t in enumerate(stamps):
            row = [repr(float(t))]
            for n in names:
                i = index[n].get(t)
                row.append(_cell(d["scalars"][n][1][i]) if i is not None else "")
            w.writerow(row)
    if d["traces"]:
        with open(out.with_name(out.stem + "_traces.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["topic", "cycle", "time [s]", "theta [CAD]", "p [bar]"])
            for topic, (tstamps, theta, matrix) in sorted(d["traces"].items()):
                for k in range(matrix.shape[0]):
                    for th, p in zip(theta, matrix[k]):
                        w.writerow([topic, k, repr(float(tstamps[k])), repr(float(th)),
                                    _cell(p)])
    return {"channels": len(names), "cycles": len(stamps), "traces": len(d["traces"]),
            "file": str(out)}
