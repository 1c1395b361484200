"""The combustion analyzer's section of REPORT.md: accuracy in the closed loop and sensitivity.

From the recorded runs of the analyzer cases (``config/cases/analyzer/``): analysed minus true
CA50 over every fired cycle (parity figure, error table), the adaptive loop's true CA50 error,
and one cycle's measured trace with its heat-release and burned-fraction curves, recomputed
from the bag with the same pure functions as the node. Without ROS, over Table 2's operating
range: what each sensor error alone, and each alternative method, does to the analysed CA50.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from dualfuel_ros.control import combustion_analysis as ca
from dualfuel_ros.engine import gas_exchange as gx
from dualfuel_ros.engine.cycle import closed_cycle
from dualfuel_ros.engine.pressure_sensor import PressureSensor, PressureSensorSpec, grid_from_label
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.orchestration import plots
from dualfuel_ros.orchestration.recording import read_bag

CASES = ("case1", "case4", "noise")
"""The analyzer cases of the report, config/cases/analyzer/<name>.yaml."""

MEAN_TARGET, RMS_TARGET, LOOP_TARGET = 0.15, 0.26, 0.2
"""CAD: |mean| and RMS of analysed - true CA50; the adaptive loop's true CA50 error."""

IDEAL = PressureSensorSpec.ideal()
DEFAULT = PressureSensorSpec()
_TDC_ALONE = dataclasses.replace(IDEAL, tdc_error=DEFAULT.tdc_error)
SCENARIOS = (
    ("ideal sensor and encoder (0.2 CAD)", IDEAL, {}),
    ("encoder resolution 1 CAD alone", dataclasses.replace(IDEAL, resolution=1.0), {}),
    ("TDC error 0.3 CAD alone, estimated from 2 motored cycles", _TDC_ALONE, {}),
    ("TDC error 0.3 CAD alone, not corrected", _TDC_ALONE, {"estimate_tdc": False}),
    ("gain error +-2 % alone", dataclasses.replace(IDEAL, gain_error=DEFAULT.gain_error), {}),
    ("drifting offset up to 0.3 bar alone",
     dataclasses.replace(IDEAL, offset_max=DEFAULT.offset_max, offset_drift=DEFAULT.offset_drift),
     {}),
    ("white noise 0.05 bar alone", dataclasses.replace(IDEAL, noise=DEFAULT.noise), {}),
    ("thermal shock 0.5 bar alone (default: none)",
     dataclasses.replace(IDEAL, thermal_shock=0.5), {}),
    ("all default errors (the analyzer's default methods)", DEFAULT, {}),
    ("all default errors, net heat release (no wall heat)", DEFAULT, {"method": "net"}),
    ("all default errors, Rassweiler-Withrow", DEFAULT, {"method": "rassweiler_withrow"}),
    ("all default errors, polytropic least-squares pegging", DEFAULT, {"peg": "polytropic"}),
)
"""(label, sensor, analysis options) of the sensitivity table."""


def table2_points(n: int, seed: int = 0) -> dict:
    """Draw ``n`` operating points uniformly over Table 2's ranges."""
    rng = np.random.default_rng(seed)
    return {"p_ivc": rng.uniform(2.85, 4.37, n), "t_ivc": rng.uniform(372.0, 409.0, n),
            "speed": rng.uniform(1200.0, 1500.0, n), "phi_di": rng.uniform(0.2, 0.5, n),
            "phi_ng": rng.uniform(0.2, 0.7, n), "egr": rng.uniform(0.0, 0.5, n),
            "soi": rng.uniform(-20.0, -10.0, n)}


def table2_cycles(n: int, seed: int = 0) -> dict:
    """Run fired and motored closed cycles at :func:`table2_points`: true traces and CA50."""
    x = table2_points(n, seed)
    args = (x["p_ivc"], x["t_ivc"], x["speed"], x["phi_di"], x["phi_ng"], x["egr"],
            0.08, 2e-4, 0.08)
    fired = closed_cycle(gx.trapped_charge(*args, True).charge, x["soi"])
    motored = closed_cycle(gx.trapped_charge(*args, False).charge, x["soi"])
    return {**x, "theta": fired.theta, "fired": fired.pressure, "burned": fired.burned_fraction,
            "motored": motored.pressure, "ca50": fired.ca50}


def analysed_errors(cycles: dict, spec: PressureSensorSpec, method: str = "gross",
                    estimate_tdc: bool = True, peg: str = "manifold") -> np.ndarray:
    """Return analysed minus true CA50 at each point of ``cycles`` through the sensor ``spec``.

    Two measured motored cycles give the TDC estimate, then the fired cycle is analysed.
    """
    errors = []
    for k in range(cycles["ca50"].size):
        sensor = PressureSensor(spec, cycles["theta"], seed=k)
        state = (cycles["p_ivc"][k], cycles["t_ivc"][k], cycles["speed"][k])
        motored = np.array([sensor.measure(cycles["motored"][k]) for _ in range(2)])
        tdc = ca.estimate_tdc_offset(sensor.angles, motored, *state) if estimate_tdc else 0.0
        grid = ca.AnalysisGrid(sensor.angles, tdc)
        trace = sensor.measure(cycles["fired"][k], cycles["burned"][k])
        r = ca.analyse_cycle(trace, grid, *state, method=method, peg=peg)
        errors.append(r.ca50 - cycles["ca50"][k])
    return np.array(errors)


def _stats(e: np.ndarray) -> dict:
    ok = np.isfinite(e)
    return {"mean": float(np.mean(e[ok])), "rms": float(np.sqrt(np.mean(e[ok] ** 2))),
            "max": float(np.max(np.abs(e[ok]))), "refused": int(np.sum(~ok)),
            "points": int(e.size)}


def sensitivity(n_points: int = 40, seed: int = 0) -> list[dict]:
    """Compute each row of :data:`SCENARIOS`: mean, RMS, max |error| of the analysed CA50, CAD."""
    cycles = table2_cycles(n_points, seed)
    return [{"label": label, **_stats(analysed_errors(cycles, spec, **options))}
            for label, spec, options in SCENARIOS]


def example_cycle(bag, cycle: int, namespace: str = "") -> dict:
    """Reanalyse one cycle of a run of the analyzer from its bag with the node's functions.

    The TDC offset is estimated from the run's first two motored cycles, as the node does;
    ``namespace`` is the run's (``dualfuel run --namespace``).
    """
    names = (T.P_IVC, T.T_IVC, T.SPEED, T.PHI_DI, T.CA50, T.COMBUSTION["ca50"])
    topic = {t: T.resolve(t, namespace) for t in (T.CYLINDER_PRESSURE_MEASURED, *names)}
    data = read_bag(bag, set(topic.values()))
    data = {t: data.get(name, []) for t, name in topic.items()}
    msgs = data[T.CYLINDER_PRESSURE_MEASURED]
    traces = [np.asarray(m.data) for _, m in msgs]
    angles = grid_from_label(msgs[0][1].layout.dim[0].label)
    value = {t: [m.data for _, m in data[t]] for t in names}
    motored = [k for k, phi in enumerate(value[T.PHI_DI]) if phi <= 0.0][:2]
    state = [(value[T.P_IVC][k], value[T.T_IVC][k], value[T.SPEED][k]) for k in motored]
    tdc = ca.estimate_tdc_offset(angles, np.array([traces[k] for k in motored]), *zip(*state))
    grid = ca.AnalysisGrid(angles, tdc)
    r = ca.analyse_cycle(traces[cycle], grid, value[T.P_IVC][cycle], value[T.T_IVC][cycle],
                         value[T.SPEED][cycle])
    return {"cycle": cycle, "theta": grid.theta, "measured": traces[cycle],
            "pegged": traces[cycle] - r.offset, "analysis": r, "tdc_offset": tdc,
            "ca50_true": value[T.CA50][cycle],
            "ca50_published": value[T.COMBUSTION["ca50"]][cycle]}


def case_errors(traces: dict) -> dict:
    """Return analysed - true CA50 over a run's fired cycles and the cycles without a CA50."""
    fired = np.isfinite(traces["ca50"])
    e = (traces["analysed_ca50"] - traces["ca50"])[fired]
    ok = np.isfinite(e)
    st = _stats(e)
    return {"errors": e[ok], "true": traces["ca50"][fired][ok],
            "analysed": traces["analysed_ca50"][fired][ok], "fired": int(fired.sum()),
            "no_ca50": st["refused"], "mean": st["mean"], "rms": st["rms"], "max": st["max"]}


INTRO = (
    "In these runs (`config/cases/analyzer/`, `ca50_source: analyzer`) the plant publishes no "
    "CA50 sensor reading: its pressure sensor and crank encoder deliver "
    "`/engine/cylinder_pressure_measured` and the `combustion_analyzer` node computes "
    "`/engine/ca50_measured` from it (pegging to P_IVC, TDC offset from the two motored "
    "cycles, 1-CAD moving average, gross apparent heat release with gamma(T) and Woschni wall "
    "heat). The adaptive controller closes its loop on that CA50.")

METHODS_TEXT = (
    "The method rows are why the analyzer uses the gross release and manifold pegging: the net "
    "release leaves out the wall heat, which grows through combustion, so its burned fraction "
    "reaches 0.5 early; Rassweiler-Withrow's constant exponent does the same and worse. The "
    "polytropic fit's fixed exponent misreads the offset on a compression with wall heat. The "
    "analysis uses the same literature correlations (Heywood's gamma(T), Woschni) as the "
    "virtual engine, so its ideal-sensor error is smaller than it would be on a real engine.")


def render(results: dict, traces: dict, figures: Path, sens: list[dict]) -> list[str]:
    """Return the REPORT.md lines of the analyzer section; write its two figures."""
    stats = {name: case_errors(traces[name]["adaptive"]) for name in CASES}
    true = np.concatenate([s["true"] for s in stats.values()])
    analysed = np.concatenate([s["analysed"] for s in stats.values()])
    plots.parity(true, analysed, "CA50", figures / "analyzer_ca50_parity.png",
                 subtitle="every fired cycle of the analyzer cases",
                 axis_names=("true CA50 of the virtual engine",
                             "CA50 from the combustion analyzer"))
    tr = traces["noise"]["adaptive"]
    fired = np.isfinite(tr["ca50"]) & (tr["time"] >= 1.0)
    noise_sd = float(np.std((tr["ca50"] - tr["ca50_ref"])[fired]))
    run1 = results["case1"][1]["runs"]["adaptive"]
    ex = example_cycle(Path(run1["bag"]), min(50, run1["cycles"] // 2))
    plots.analysis_figure(ex, figures / "analyzer_cycle.png")
    lines = ["## CA50 from the cylinder-pressure trace (combustion analyzer)", "", INTRO, "",
             "| run | fired cycles | no CA50 | analysed - true CA50: mean / RMS / max, CAD | "
             "adaptive loop: true CA50 - reference at steady state, CAD | targets met |",
             "|---|---|---|---|---|---|"]
    for name in CASES:
        s = stats[name]
        m = results[name][1]["runs"]["adaptive"]
        sses = [c["steady_state_error"] for c in m["conditions"] if c.get("steady_state_error")]
        lo, hi = min(x["min"] for x in sses), max(x["max"] for x in sses)
        ok = abs(s["mean"]) <= MEAN_TARGET and s["rms"] <= RMS_TARGET
        loop_ok = -LOOP_TARGET <= lo and hi <= LOOP_TARGET
        verdict = (f"{'yes' if ok else 'NO'} (error), {'yes' if loop_ok else 'NO'} (loop)"
                   if name != "noise" else "n/a: a sensor 10x noisier than the default")
        lines.append(f"| {results[name][0].name} | {s['fired']} | {s['no_ca50']} | "
                     f"{s['mean']:+.3f} / {s['rms']:.3f} / {s['max']:.3f} | "
                     f"{lo:+.3f} .. {hi:+.3f} | {verdict} |")
    r = ex["analysis"]
    lines += ["", f"Targets: |mean| <= {MEAN_TARGET} CAD and RMS <= {RMS_TARGET} CAD for "
              f"analysed - true CA50 with the default sensor errors; the loop within "
              f"+-{LOOP_TARGET} CAD. In the noise run (white noise 0.5 bar, thermal shock 0.3 "
              f"bar) "
              f"the adaptive loop follows each cycle's measurement error, as in Fig. 8: SD of the "
              f"true CA50 error {noise_sd:.3f} CAD, of the analysed - true CA50 "
              f"{np.std(stats['noise']['errors']):.3f} CAD.", "",
              "![analysed vs true CA50](figures/analyzer_ca50_parity.png) "
              "![one analysed cycle](figures/analyzer_cycle.png)", "",
              f"The cycle shown is cycle {ex['cycle']} of the Case 1 run: TDC offset estimated "
              f"{ex['tdc_offset']:+.3f} CAD (the sensor's is {DEFAULT.tdc_error:+.1f}), peg "
              f"offset {r.offset:+.3f} bar, CA50 {r.ca50:.3f} CAD aTDC (published "
              f"{ex['ca50_published']:.3f}, true {ex['ca50_true']:.3f}).", "",
              f"### Sensitivity: each sensor error alone, over Table 2's range "
              f"({sens[0]['points']} operating points, no ROS)", "",
              "| sensor chain / method | analysed - true CA50 mean, CAD | RMS, CAD | max, CAD "
              "| refused |", "|---|---|---|---|---|"]
    for row in sens:
        lines.append(f"| {row['label']} | {row['mean']:+.3f} | {row['rms']:.3f} | "
                     f"{row['max']:.3f} | {row['refused']} |")
    return lines + ["", METHODS_TEXT, ""]
