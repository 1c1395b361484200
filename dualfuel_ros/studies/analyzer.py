"""The combustion analyzer's section of REPORT.md: accuracy in the closed loop and sensitivity.

From the recorded runs of the analyzer cases (``config/cases/analyzer/``): analysed minus true
CA50 over every fired cycle (parity figure, error table), the adaptive loop's true CA50 error,
and one cycle's measured trace with its heat-release and burned-fraction curves, recomputed
from the bag with the same pure functions as the node. Without ROS, over Table 2's operating
range: what each sensor error alone, and each alternative method, does to the analysed CA50.
In the loop without DDS (bit for bit the graph): the analysed CA50's bias and RMS and the
adaptive and combined loops' true CA50 under each model mismatch between plant and analyzer
(:func:`mismatch_rows`; ``python -m dualfuel_ros.studies.analyzer`` prints them).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from dualfuel_ros.control.analyzer import AnalyzerStep
from dualfuel_ros.engine import gas_exchange as gx
from dualfuel_ros.engine.cycle import closed_cycle
from dualfuel_ros.engine.pressure_sensor import PressureSensor, PressureSensorSpec
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.ros.bag import read_bag
from dualfuel_ros.sim import figures as plots

CASES = ("case1", "case4", "noise")
"""The analyzer cases of the report, config/cases/analyzer/<name>.yaml."""

MEAN_TARGET, RMS_TARGET, LOOP_TARGET = 0.15, 0.30, 0.2
"""CAD: |mean| and RMS of analysed - true CA50; the adaptive loop's true CA50 error."""

IDEAL = PressureSensorSpec.ideal()
DEFAULT = PressureSensorSpec()
_TDC_ALONE = dataclasses.replace(IDEAL, tdc_error=DEFAULT.tdc_error)
SCENARIOS = (
    ("ideal sensor and encoder (0.2 CAD)", IDEAL, {}),
    ("encoder resolution 1 CAD alone", dataclasses.replace(IDEAL, resolution=1.0), {}),
    ("TDC error 0.3 CAD alone, estimated from 2 motored cycles", _TDC_ALONE, {}),
    ("TDC error 0.3 CAD alone, not estimated", _TDC_ALONE, {"estimate_tdc": False}),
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
    ("all default errors, pressure ratio (Sellnau 2000)", DEFAULT, {"method": "pressure_ratio"}),
    ("all default errors, manifold pegging (P_IVC = MAP)", DEFAULT, {"peg": "manifold"}),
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


FIRED_CYCLES = 10
"""Fired cycles :func:`analysed_errors` analyses at each point (the last one's error is taken):
the analyzer's running estimates from the fired cycles (the burned gas's gamma offset) settle
as in a run."""


def analysed_errors(cycles: dict, spec: PressureSensorSpec, fired: int = FIRED_CYCLES,
                    **options) -> np.ndarray:
    """Return analysed minus true CA50 at each point of ``cycles`` through the sensor ``spec``.

    A fresh :class:`AnalyzerStep` (``options`` its keyword arguments) sees two measured motored
    cycles (its TDC, compression-ratio and heat-loss estimates), then the fired cycle measured
    ``fired`` times (the error of the last).
    """
    errors = []
    for k in range(cycles["ca50"].size):
        sensor = PressureSensor(spec, cycles["theta"], seed=k)
        state = (cycles["p_ivc"][k], cycles["t_ivc"][k], cycles["speed"][k])
        step = AnalyzerStep(**options)
        for j in range(2):
            step.step(j, sensor.label, sensor.measure(cycles["motored"][k]), *state, 0.0, 0.0)
        for j in range(fired):
            trace = sensor.measure(cycles["fired"][k], cycles["burned"][k])
            out = step.step(2 + j, sensor.label, trace, *state, cycles["phi_di"][k],
                            cycles["phi_ng"][k])
        errors.append(out.ca50 - cycles["ca50"][k])
    return np.array(errors)


def combustion_loss_calibration(n_points: int = 40, seed: int = 0,
                                bounds: tuple = (0.0, 10.0), fired: int = 400,
                                spec: PressureSensorSpec = IDEAL) -> np.ndarray:
    """Return per Table 2 point the combustion heat-loss coefficient (m/s) of its true CA50.

    The calibration of ``combustion_analysis.COMBUSTION_LOSS`` (its median): the noise-free
    traces of :func:`table2_cycles` through an ideal sensor, a fresh :class:`AnalyzerStep` fed
    the two motored cycles (its TDC, compression-ratio, heat-loss and gamma estimates) and
    ``fired`` times the fired cycle (its fired-cycle compression-ratio estimate, converged as
    in a run), then the coefficient for which the fired cycle's analysed CA50 equals the
    engine's (Brent's method within ``bounds``; NaN where it is not bracketed), the burned
    gas's gamma offset converged for each coefficient (its fit iterated to its fixed point, as
    the analyzer's running mean converges on a steady trace).
    """
    from scipy.optimize import brentq

    from dualfuel_ros.control import combustion_analysis as ca
    cycles = table2_cycles(n_points, seed)
    out = np.full(n_points, np.nan)
    for k in range(n_points):
        sensor = PressureSensor(spec, cycles["theta"], seed=k)
        state = (cycles["p_ivc"][k], cycles["t_ivc"][k], cycles["speed"][k])
        step = AnalyzerStep()
        for j in range(2):
            step.step(j, sensor.label, sensor.measure(cycles["motored"][k]), *state, 0.0, 0.0)
        trace = sensor.measure(cycles["fired"][k], cycles["burned"][k])
        lam = 1.0 / (cycles["phi_di"][k] + cycles["phi_ng"][k])
        for j in range(fired):
            step.step(2 + j, sensor.label, trace, *state, cycles["phi_di"][k],
                      cycles["phi_ng"][k])

        def error(coeff, trace=trace, state=state, lam=lam, step=step, k=k):
            offset = step.burned_gamma_offset
            for _ in range(8):
                r = ca.analyse_cycle(trace, step.grid, *state, lam=lam,
                                     heat_scale=step.heat_scale, combustion_loss=coeff,
                                     burned_gamma_offset=offset)
                if not (step.estimate_burned_gamma and np.isfinite(r.burned_gamma_fit)):
                    break
                offset = r.burned_gamma_fit
            return r.ca50 - cycles["ca50"][k]

        lo, hi = error(bounds[0]), error(bounds[1])
        if np.isfinite(lo) and np.isfinite(hi) and lo * hi < 0.0:
            out[k] = brentq(error, *bounds, xtol=1e-4)
    return out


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
    """Reanalyse one cycle of a run of the analyzer from its bag with the node's step.

    The run's cycles up to ``cycle`` are fed to an :class:`AnalyzerStep`, as the node did;
    ``namespace`` is the run's (``dualfuel run --namespace``).
    """
    names = (T.P_IVC, T.T_IVC, T.SPEED, T.PHI_DI, T.PHI_NG, T.CA50, T.COMBUSTION["ca50"])
    topic = {t: T.resolve(t, namespace) for t in (T.CYLINDER_PRESSURE_MEASURED, *names)}
    data = read_bag(bag, set(topic.values()))
    data = {t: data.get(name, []) for t, name in topic.items()}
    msgs = data[T.CYLINDER_PRESSURE_MEASURED]
    traces = [np.asarray(m.data) for _, m in msgs]
    label = msgs[0][1].layout.dim[0].label
    value = {t: [m.data for _, m in data[t]] for t in names}
    step = AnalyzerStep()
    for k in range(cycle + 1):
        out = step.step(k, label, traces[k], *(value[t][k] for t in names[:5]))
    r = out.result
    return {"cycle": cycle, "theta": step.grid.theta, "measured": traces[cycle],
            "pegged": traces[cycle] - r.offset, "analysis": r, "tdc_offset": step.tdc_offset,
            "compression_ratio": step.compression_ratio,
            "ca50_true": value[T.CA50][cycle],
            "ca50_published": value[T.COMBUSTION["ca50"]][cycle]}


MISMATCHES = (
    ("none", {}),
    ("plant wall heat x0.7 (`plant.wall_heat_scale: 0.7`)", {"wall_heat_scale": 0.7}),
    ("plant wall heat x1.3 (`plant.wall_heat_scale: 1.3`)", {"wall_heat_scale": 1.3}),
    ("MAP (`p_ivc`) sensor bias +0.1 bar", {"sensors": {"p_ivc": {"bias": 0.1}}}),
    ("charge temperature (`t_ivc`) estimate -20 K", {"sensors": {"t_ivc": {"bias": -20.0}}}),
)
"""(label, plant settings) of the model-mismatch table, on Case 1 with the analyzer."""

MISMATCH_CONTROLLERS = ("adaptive", "combined")
"""The loops closed on the analysed CA50 in the mismatch table."""

SIX_CYLINDER_VARIATION = {"compression_ratio": 0.3, "seed": 0}
"""The six-cylinder mismatch: compression-ratio SD 0.3 (the other deviations at their
defaults)."""


def _loop_row(case, controller: str) -> dict:
    from dualfuel_ros.sim.loop import run_loop
    from dualfuel_ros.sim.metrics import run_metrics
    tr = run_loop(case, controller).traces
    rows = []
    for c, cyl in ((tr["cylinders"].items()) if case.cylinders > 1 else [(1, tr)]):
        fired = np.isfinite(cyl["ca50"])
        m = run_metrics(tr["time"], cyl["ca50"], tr["ca50_ref"], cyl["soi"], fired, case)
        sses = [x["steady_state_error"] for x in m["conditions"] if x.get("steady_state_error")]
        st = _stats((cyl["analysed_ca50"] - cyl["ca50"])[fired])
        rows.append({"cylinder": c, "mean": st["mean"], "rms": st["rms"], "refused": st["refused"],
                     "loop_min": min(x["min"] for x in sses),
                     "loop_max": max(x["max"] for x in sses),
                     "compression_ratio": float(cyl["compression_ratio_estimate"][-1]),
                     "tdc_offset": float(cyl["tdc_offset_estimate"][-1])})
    return rows


def mismatch_rows() -> list[dict]:
    """Analysed - true CA50 and the loops' true CA50 under each model mismatch (no ROS).

    Case 1 with the analyzer (``config/cases/analyzer/case1.yaml``) under each of
    :data:`MISMATCHES`, and the six-cylinder analyzer case with
    :data:`SIX_CYLINDER_VARIATION` (one row per cylinder, its true compression ratio given),
    each run with the adaptive and with the combined controller closed on the analysed CA50.
    """
    from dualfuel_ros.cases import load_case
    from dualfuel_ros.engine.multicylinder import draw_deviations
    from dualfuel_ros.resources import config_path
    base = load_case(config_path("cases", "analyzer", "case1.yaml"))
    out = []
    for label, plant in MISMATCHES:
        settings = {**base.plant, **plant,
                    "sensors": {**base.plant.get("sensors", {}), **plant.get("sensors", {})}}
        for ctl in MISMATCH_CONTROLLERS:
            case = dataclasses.replace(base, plant=settings, controllers=(ctl,), shadow=True)
            out += [{"mismatch": label, "controller": ctl, **r} for r in _loop_row(case, ctl)]
    six = load_case(config_path("cases", "six_cylinder", "analyzer_balancing.yaml"))
    six = dataclasses.replace(six, cylinder_variation=dict(SIX_CYLINDER_VARIATION))
    variation = dict(SIX_CYLINDER_VARIATION)
    dev = draw_deviations(6, variation, variation.pop("seed"))
    for ctl in MISMATCH_CONTROLLERS:
        case = dataclasses.replace(six, controllers=(ctl,), shadow=True)
        for r in _loop_row(case, ctl):
            cr = 17.0 + dev[r["cylinder"] - 1].compression_ratio
            out.append({"mismatch": f"six cylinders, CR SD 0.3: cylinder {r['cylinder']} "
                        f"(CR {cr:.2f})", "controller": ctl, **r})
    return out


def mismatch_lines(rows: list[dict]) -> list[str]:
    """Return the Markdown table of :func:`mismatch_rows`."""
    lines = ["| mismatch | loop on the analysed CA50 | analysed - true CA50 mean / RMS, CAD | "
             "loop: true CA50 - reference at steady state, CAD | CR, TDC offset estimated | "
             "targets met |", "|---|---|---|---|---|---|"]
    for r in rows:
        ok = abs(r["mean"]) <= MEAN_TARGET and r["rms"] <= RMS_TARGET
        loop_ok = -LOOP_TARGET <= r["loop_min"] and r["loop_max"] <= LOOP_TARGET
        lines.append(f"| {r['mismatch']} | {r['controller']} | {r['mean']:+.3f} / "
                     f"{r['rms']:.3f} | {r['loop_min']:+.3f} .. {r['loop_max']:+.3f} | "
                     f"{r['compression_ratio']:.2f}, {r['tdc_offset']:+.3f} CAD | "
                     f"{'yes' if ok else 'NO'} (error), {'yes' if loop_ok else 'NO'} (loop) |")
    return lines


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
    "`/engine/ca50_measured` from it with thermodynamics of its own, not the plant's: "
    "least-squares pegging on the compression stroke, TDC offset, compression ratio and "
    "heat-loss multiplier from the motored cycles' first-law closure, 1-CAD moving average, "
    "gross apparent heat release with gamma(T, lambda) and Hohenberg's wall heat plus a "
    "combustion term (the pressure rise over the motored pressure, its coefficient calibrated "
    "once), trapped mass from MAP and the "
    "charge-temperature estimate (`dualfuel_ros/control/combustion_analysis.py`). The adaptive "
    "controller closes its loop on that CA50.")

METHODS_TEXT = (
    "The method rows: the net release leaves out the wall heat, which grows through "
    "combustion, so its burned fraction reaches 0.5 early; Rassweiler-Withrow's constant "
    "exponent does the same and worse. Manifold pegging assumes P_IVC = MAP, which holds in "
    "this plant by construction and not on a real engine. The analysis shares no correlation "
    "with the virtual engine (its gamma, heat loss, trapped mass and pegging are its own), so "
    "the bias under the mismatches below is what it would be against a different engine.")


def render(results: dict, traces: dict, figures: Path, sens: list[dict],
           mismatch: list[dict] | None = None) -> list[str]:
    """Return the REPORT.md lines of the analyzer section; write its two figures.

    ``mismatch`` is :func:`mismatch_rows` (computed here when None).
    """
    mismatch = mismatch_rows() if mismatch is None else mismatch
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
    lines += ["", METHODS_TEXT, "", "### Model mismatch between the plant and the analyzer", "",
              MISMATCH_TEXT, ""]
    return lines + mismatch_lines(mismatch) + [""]


MISMATCH_TEXT = (
    "Issue 20 measured the analyzer that shared the plant's equations: gamma -0.01 gave +0.23 "
    "CAD, Woschni x0.7 +0.19 CAD, a P_IVC reference +0.1 bar +0.14 CAD, T_IVC -20 K +0.15 CAD, "
    "compression ratio 16.7 / 17.3 +0.27 / -0.21 CAD. The analyzer with its own thermodynamics "
    "and per-cylinder compression-curve estimates, in the loop without DDS (bit for bit the "
    "graph), Case 1 with the default sensor chain (`python -m "
    "dualfuel_ros.studies.analyzer` prints this table):")


def main() -> int:
    """Print the model-mismatch table: ``python -m dualfuel_ros.studies.analyzer``."""
    print("\n".join(mismatch_lines(mismatch_rows())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
