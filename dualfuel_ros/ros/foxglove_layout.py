"""The Foxglove layout of the live view, ``config/foxglove/dualfuel.json``, generated from code.

The file is a layout as Foxglove exports and imports it (``configById``: one entry per panel,
``layout``: the mosaic tree of panel ids; Layouts > Import from file), for a graph in the
default namespace served by ``dualfuel live`` or ``dualfuel run --live``:

- CA50 (true, measured, analysed) against the reference, and each controller's SOI beside the
  SOI the injector received and used (the controllers of :data:`CONTROLLER_SOI`: whichever
  drives, the others in shadow);
- the EGR estimate (Eqn 69) against the true EGR and the EGR command;
- the cylinder-pressure trace as a p-theta curve (the bridge's ``/engine/cylinder_pressure/plot``
  channel, crank angle on x) and the peak pressure;
- the diagnostics of every node, and the Parameters panel with ``CA50_ref_offset``.

Regenerate it after a topic or controller changes::

    python -m dualfuel_ros.ros.foxglove_layout          # rewrite the file
    python -m dualfuel_ros.ros.foxglove_layout --check  # status 1 if out of date
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dualfuel_ros.control import registry
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.ros.live import PLOT_SUFFIX

LAYOUT_FILE = Path(__file__).resolve().parents[2] / "config" / "foxglove" / "dualfuel.json"

CONTROLLER_SOI = {name: registry.get(name).topic("soi") for name in registry.builtin_names()}
"""Each built-in controller's SOI command topic, by name (from the controller registry; a
plug-in's ``/control/<name>/soi`` is served too and can be added to the plot in Foxglove)."""

COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2"]


def _abs(topic: str) -> str:
    return T.resolve(topic)


def _series(topic: str, label: str, i: int, field: str = "data", **extra) -> dict:
    return {"value": f"{_abs(topic)}.{field}", "enabled": True, "timestampMethod": "receiveTime",
            "label": label, "color": COLORS[i % len(COLORS)], **extra}


def _time_plot(title: str, series: list[dict], y_label: str, **limits) -> dict:
    return {**limits, "foxglovePanelTitle": title, "paths": series, "showLegend": True,
            "legendDisplay": "left", "sidebarDimension": 230,
            "showPlotValuesInLegend": True, "isSynced": True,
            "xAxisVal": "timestamp", "timeWindowMode": "sliding", "followingViewWidth": 30,
            "yAxisLabel": y_label, "showXAxisLabels": True, "showYAxisLabels": True}


def layout() -> dict:
    """Return the layout document (see the module docstring)."""
    ca50 = _time_plot("CA50 and reference (CAD aTDC)", [
        _series(T.CA50_REF, "reference CA50_ref (incl. CA50_ref_offset)", 0,
                lineStyle="dashed"),
        _series(T.CA50, "CA50 (true)", 1),
        _series(T.CA50_MEASURED, "CA50 measured (controller feedback)", 2),
        _series(T.COMBUSTION["ca50"], "CA50 analysed (combustion analyzer)", 3),
    ], "CAD aTDC")
    soi = _time_plot("SOI commands (CAD aTDC)", [
        *(_series(topic, f"{name} SOI", i) for i, (name, topic) in
          enumerate(CONTROLLER_SOI.items())),
        _series(T.SOI_CMD, "SOI to the injector", len(CONTROLLER_SOI), lineStyle="dashed"),
        _series(T.SOI_APPLIED, "SOI applied", len(CONTROLLER_SOI) + 1, lineStyle="dotted"),
    ], "CAD aTDC")
    egr = _time_plot("EGR: estimate vs true (mass fraction)", [
        _series(T.EGR_ESTIMATE, "EGR estimate (Eqn 69)", 0),
        _series(T.EGR, "EGR true", 1),
        _series(T.DEMAND["egr"], "EGR command", 2, lineStyle="dashed"),
    ], "-", minYValue=0.0, maxYValue=0.6)
    plot = _abs(T.CYLINDER_PRESSURE) + PLOT_SUFFIX
    p_theta = {"foxglovePanelTitle": "Cylinder pressure p(theta), latest cycle",
               "paths": [{"value": f"{plot}.pressure[:]", "enabled": True,
                          "timestampMethod": "receiveTime", "label": "p (bar)",
                          "color": COLORS[0], "showLine": True}],
               "xAxisVal": "currentCustom",
               "xAxisPath": {"value": f"{plot}.crank_angle[:]", "enabled": True},
               "xAxisLabel": "crank angle (CAD aTDC)", "yAxisLabel": "bar",
               "showLegend": False, "showXAxisLabels": True, "showYAxisLabels": True}
    p_max = _time_plot("Peak pressure (bar)", [_series(T.CYLINDER_PRESSURE + PLOT_SUFFIX,
                                                       "p_max", 0, field="p_max")], "bar")
    diagnostics = {"foxglovePanelTitle": "Diagnostics", "topicToRender": T.DIAGNOSTICS,
                   "sortByLevel": True, "minLevel": 0, "pinnedIds": [], "hardwareIdFilter": ""}
    panels = {"Plot!ca50": ca50, "Plot!soi": soi, "Plot!egr": egr, "Plot!ptheta": p_theta,
              "Plot!pmax": p_max, "DiagnosticSummary!diagnostics": diagnostics,
              "Parameters!calibration": {"foxglovePanelTitle": "Calibration (CA50_ref_offset)"}}
    mosaic = {
        "direction": "row", "splitPercentage": 62,
        "first": {"direction": "column", "splitPercentage": 34, "first": "Plot!ca50",
                  "second": {"direction": "column", "splitPercentage": 50,
                             "first": "Plot!soi", "second": "Plot!egr"}},
        "second": {"direction": "column", "splitPercentage": 45,
                   "first": {"direction": "column", "splitPercentage": 70,
                             "first": "Plot!ptheta", "second": "Plot!pmax"},
                   "second": {"direction": "column", "splitPercentage": 70,
                              "first": "DiagnosticSummary!diagnostics",
                              "second": "Parameters!calibration"}},
    }
    return {"configById": panels, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1}, "layout": mosaic}


def layout_text() -> str:
    """Return the layout file's text."""
    return json.dumps(layout(), indent=2) + "\n"


def referenced_topics(doc: dict) -> set[str]:
    """Return the channel names the layout's panels read (message paths without their fields)."""
    out = set()
    for config in doc["configById"].values():
        for path in [*config.get("paths", []), config.get("xAxisPath") or {}]:
            if path.get("value"):
                out.add(path["value"].split(".", 1)[0])
        if config.get("topicToRender"):
            out.add(config["topicToRender"])
    return out


def main(argv=None) -> int:
    """Write (or ``--check``) :data:`LAYOUT_FILE`; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the file is out of date")
    args = parser.parse_args(argv)
    text = layout_text()
    if args.check:
        current = LAYOUT_FILE.read_text() if LAYOUT_FILE.exists() else ""
        if current != text:
            print(f"{LAYOUT_FILE} is out of date: run python -m "
                  "dualfuel_ros.ros.foxglove_layout", file=sys.stderr)
            return 1
        return 0
    LAYOUT_FILE.parent.mkdir(parents=True, exist_ok=True)
    LAYOUT_FILE.write_text(text)
    print(f"wrote {LAYOUT_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
