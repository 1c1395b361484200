"""The combined controller's part of ``dualfuel report``.

Its targets, the calibrations, the unseen cases (``config/cases/unseen/``), the noise and
variability tests with the three controllers, and the design's trade-off.

The graph runs come from :func:`dualfuel_ros.studies.report.run`; the feedforward with
each calibration and the trade-off sweep use the graph's loop without ROS
(``sim/loop.py``, :mod:`dualfuel_ros.studies.tradeoff`), a few thousand cycles.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from dualfuel_ros.cases import case_document, load_case, parse_case
from dualfuel_ros.control.combined import FilterSettings, steady_state
from dualfuel_ros.model import fitting as cal
from dualfuel_ros.model.coefficients import CALIBRATION_FILES, load_coefficients
from dualfuel_ros.resources import config_path
from dualfuel_ros.sim.loop import run_loop
from dualfuel_ros.sim.metrics import ramp_cycles, run_metrics
from dualfuel_ros.studies import calibration as calibrate

VARIABILITY_CASES = ("variability_low", "variability")
"""Case files of the variability test (config/cases/)."""

BAND = 0.1
"""Steady-state error target of the combined controller, +- CAD."""

SETTLING = 5
"""Settling target of the combined controller, cycles after a ramp ends."""

OVERSHOOT = 0.5
"""Overshoot target of the combined controller, CAD."""

NOISE_SD = 0.25
"""Noise-test target: SD of the actual CA50 error, CAD (the paper's adaptive law: 0.85)."""

MEAN = 0.1
"""Noise and variability tests: the mean error's target, +- CAD."""

VARIABILITY_RATIO = 1.05
"""Variability test: the combined controller's CA50 SD at most this times the feedforward's."""

DRIFT_SDS = (0.005, 0.02, 0.05, 0.2, 0.5, 2.0)
"""drift_sd settings (CAD per cycle) swept for the trade-off figure."""

LATE = 1.0
"""s: the noise and variability statistics start here (after the start-up transient)."""


def condition_targets(i: int, cond: dict, case, traces: dict) -> dict:
    """Check the combined controller's condition ``i`` against its case targets.

    Returns ``ramp`` (cycles of the ramp that begins it), ``after`` (settling cycles after the
    ramp ends, None: not settled) and the verdicts ``band`` (steady-state error within
    +-:data:`BAND`), ``settling`` (within :data:`SETTLING` cycles after the ramp), ``overshoot``
    (at most :data:`OVERSHOOT`) and ``met`` (all three).
    """
    sse = cond["steady_state_error"]
    settle = cond.get("settling_cycles")
    rc = ramp_cycles(case, traces, i)
    after = None if settle is None else max(settle - rc, 0)
    out = {"ramp": rc, "after": after,
           "band": sse is not None and -BAND <= sse["min"] and sse["max"] <= BAND,
           "settling": after is not None and after <= SETTLING,
           "overshoot": cond.get("overshoot") is not None and cond["overshoot"] <= OVERSHOOT}
    out["met"] = out["band"] and out["settling"] and out["overshoot"]
    return out


def condition_check(name: str, i: int, cond: dict, case, traces: dict) -> str:
    """Return the expected-outcome line for the combined controller's condition ``i``."""
    sse = cond["steady_state_error"]
    settle = cond.get("settling_cycles")
    v = condition_targets(i, cond, case, traces)
    after, rc = v["after"], v["ramp"]
    ramp = f" ({after} after the {rc}-cycle ramp)" if rc and settle is not None else ""
    return (f"- {name} condition {i + 1} combined: steady-state error {sse['min']:+.3f} .. "
            f"{sse['max']:+.3f} CAD {'inside' if v['band'] else 'OUTSIDE'} +-{BAND}; settled in "
            f"{settle if settle is not None else 'no'} cycles{ramp} "
            f"({'within' if v['settling'] else 'NOT within'} {SETTLING}); overshoot "
            f"{cond['overshoot']:.3f} CAD ({'within' if v['overshoot'] else 'ABOVE'} {OVERSHOOT})"
            + (" - met" if v["met"] else " - NOT met"))


UNSEEN_FOLDER = "unseen"
"""config/cases/ folder of the unseen cases: Table A's kind of change (steps and ramps of boost,
manifold temperature, diesel fuelling, reference, speed down, EGR down), not in Table A."""


def unseen_cases() -> list:
    """Return the unseen cases (:data:`UNSEEN_FOLDER`), sorted by file name."""
    return [load_case(path)
            for path in sorted(Path(config_path("cases", UNSEEN_FOLDER)).glob("*.yaml"))]


MEASURED_POINT = ("speed", "phi_ng", "phi_di", "egr_estimate", "p_ivc", "t_ivc")
"""Traces of the measured operating point the combined controller's feedforward reads."""


def unseen_runs(cases=None) -> list[dict]:
    """Run each case (default: the unseen ones) with the combined controller alone, without DDS.

    Returns one dict per condition: ``case`` (name), ``condition`` (1-based), its metrics
    (:func:`~dualfuel_ros.sim.metrics.run_metrics`), the verdicts of
    :func:`condition_targets`, ``peak_cycle`` (cycle of the condition with the largest
    |CA50 error|, 0 = its first) and ``moved_cycle`` (the cycle in which the measured operating
    point moved most, each signal scaled by its range over the run; None for the start).
    """
    rows = []
    for case in cases if cases is not None else unseen_cases():
        alone = dataclasses.replace(case, controllers=("combined",), shadow=False)
        tr = run_loop(alone, "combined").traces
        m = run_metrics(tr["time"], tr["ca50"], tr["ca50_ref"], tr["soi"],
                        np.isfinite(tr["ca50"]), case)
        e = tr["ca50"] - tr["ca50_ref"]
        point = np.array([tr[k] for k in MEASURED_POINT])
        span = np.ptp(point, axis=1)
        move = np.r_[0.0, np.sum(np.abs(np.diff(point, axis=1))
                                 / np.where(span > 0, span, 1.0)[:, None], axis=0)]
        bounds = [int(np.argmax(np.isfinite(e)))] + [
            int(np.searchsorted(tr["time"], at + 1e-9)) for at in case.change_times()] + [e.size]
        for i, cond in enumerate(m["conditions"]):
            a, b = bounds[i], bounds[i + 1]
            rows.append({"case": case.name, "description": case.description, "condition": i + 1,
                         "metrics": cond, "peak_cycle": int(np.nanargmax(np.abs(e[a:b]))),
                         "moved_cycle": int(np.argmax(move[a:b])) if i else None,
                         **condition_targets(i, cond, case, tr)})
    return rows


def _unseen_lines(rows: list) -> list[str]:
    lines = [
        "", "### Unseen cases of the same kind", "",
        f"`config/cases/{UNSEEN_FOLDER}/`: steps and ramps of boost, manifold temperature, diesel "
        "fuelling, reference, a speed down-ramp and an EGR down-step at Table A-like points, no "
        "noise or variability; the combined controller alone, in the graph's loop without ROS "
        "(`sim/loop.py`, bit for bit the graph). Targets as for cases 1-6. Peak: the "
        "cycle of the condition with the largest error (0 = its first); moved: the cycle in "
        "which the measured operating point moved most.", "",
        "| case | condition | steady-state error (CAD) | settling after the ramp (cycles) "
        "| overshoot (CAD) | peak / moved (cycle) | verdict |", "|---|---|---|---|---|---|---|"]
    misses = []
    for r in rows:
        sse = r["metrics"]["steady_state_error"]
        band = "n/a" if sse is None else f"{sse['min']:+.3f} .. {sse['max']:+.3f}"
        after = "not settled" if r["after"] is None else str(r["after"])
        moved = "-" if r["moved_cycle"] is None else str(r["moved_cycle"])
        lines.append(f"| {r['case']} | {r['condition']} | {band} | {after} | "
                     f"{r['metrics']['overshoot']:.3f} | {r['peak_cycle']} / {moved} | "
                     + ("met" if r["met"] else "NOT met") + " |")
        if not r["met"]:
            what = [k for k in ("band", "settling", "overshoot") if not r[k]]
            text = f"{r['case']} condition {r['condition']} misses {', '.join(what)}"
            if what == ["overshoot"] and r["peak_cycle"] == r["moved_cycle"]:
                text += (f" ({r['metrics']['overshoot']:.3f} CAD, target {OVERSHOOT}) in the "
                         "cycle in which the measured operating point moved most, which the "
                         "feedforward answers alone (that cycle's CA50 reaches the filter in "
                         "the next one): the operating calibration's model error changes by "
                         "that much across the change")
            misses.append(text)
    met = sum(r["met"] for r in rows)
    lines += ["", f"Combined: {met} of {len(rows)} conditions meet all three targets"
              + (". Misses: " + "; ".join(misses) + "." if misses else ".")]
    return lines


def calibration_comparison(cases: dict, quick: bool, points: int = 300) -> dict:
    """Compare the fitted coefficient sets through the feedforward law, without ROS.

    ``cases`` maps names to the Table A cases as run. Returns the steady-state error of each
    condition with the feedforward law alone, per set, and each set's CA50 prediction error
    over fresh points (seed 1) of both calibration boxes.
    """
    sets = {name: load_coefficients(config_path("params", CALIBRATION_FILES[name]))
            for name in calibrate.CALIBRATIONS}
    steady = {}
    for name, case in cases.items():
        for set_name, coeffs in sets.items():
            alone = dataclasses.replace(case, controllers=("feedforward",), shadow=False)
            tr = run_loop(alone, "feedforward", coeffs).traces
            m = run_metrics(tr["time"], tr["ca50"], tr["ca50_ref"], tr["soi"],
                            np.isfinite(tr["ca50"]), case)
            steady[(name, set_name)] = [c["steady_state_error"]["mean"]
                                        if c["steady_state_error"] else None
                                        for c in m["conditions"]]
    boxes = {}
    for box, spec in calibrate.CALIBRATIONS.items():
        data = calibrate.generate_dataset(points // 3 if quick else points, seed=1,
                                          ranges=spec["ranges"])
        boxes[box] = {s: cal.prediction_errors(data, c) for s, c in sets.items()}
    return {"steady": steady, "boxes": boxes, "names": list(sets), "cases": list(cases)}


def render(traces: dict, results: dict, calibrations: dict, trade: list, quick: bool,
           unseen: list | None = None) -> str:
    """Return the report's section on the combined controller (Markdown).

    ``unseen``: the rows of :func:`unseen_runs` (default: run them now).
    """
    lines = _design_lines() + _calibration_lines(calibrations)
    lines += _unseen_lines(unseen_runs() if unseen is None else unseen)
    lines += _noise_lines(traces) + _variability_lines(results, traces)
    lines += _tradeoff_lines(trade, quick) + [""]
    return "\n".join(lines) + "\n"


def _design_lines() -> list[str]:
    d = FilterSettings()
    prior, gain, _ = steady_state(d.q, d.r)
    return [
        "", "## The combined controller (Eqn 71 feedforward + Kalman filter on the model error)",
        "",
        "`combined_controller` (`dualfuel_ros.control.combined`, derived in its docstring) "
        "answers a measured operating-point change through Eqn 71 at once and corrects the "
        "model error d (engine CA50 minus Eqn 22's) with a scalar Kalman filter: measured CA50 "
        "= SOI + h + d + white noise (variance r), d a random walk (variance q per cycle). "
        f"Defaults: noise_sd sqrt(r) = {d.noise_sd:g} CAD, drift_sd sqrt(q0) = {d.drift_sd:g} "
        f"CAD per cycle, so the steady-state gain of the Riccati equation is K = {gain:.4f} "
        f"(prior variance {prior:.5f} CAD^2); while the measured operating point moves the "
        f"model's prediction h, q grows by (rho dh)^2 with rho = {d.model_change_gain:g}, so "
        "the gain rises to about 1 during a change and falls back after it, and a second "
        f"state, the model error's drift rate (decay {d.rate_decay:g} per cycle, process noise "
        f"(rho_s dh)^2 with rho_s = {d.rate_change_gain:g}), predicts the drift while the EGR "
        "still settles after a change; at a constant operating point the rate dies away and "
        "the filter is the scalar one. It uses the "
        "signals of the paper's controllers only (IVC state, EGR estimate, speed, equivalence "
        "ratios, reference, measured CA50, applied SOI) and the same input guard; when the CA50 "
        "feedback is lost the feedforward part stays in charge with the last offset. Its "
        "targets: steady-state error within +-0.1 CAD, settled within 5 cycles after a ramp "
        "ends, overshoot at most 0.5 CAD (the case checks above); the noise and variability "
        "targets below."]


def _calibration_lines(c: dict) -> list[str]:
    t2, op = calibrate.TABLE2_RANGES, calibrate.OPERATING_RANGES
    lines = ["", "### Calibration for the feedforward", "",
             "| input | Table 2 box (`table2`: the paper's Fig. 4, Table 4) | operating box "
             "(`operating`: the nodes' default) |", "|---|---|---|"]
    lines += [f"| {k} | {t2[k][0]:g} .. {t2[k][1]:g} | {op[k][0]:g} .. {op[k][1]:g} |"
              for k in t2]
    lines += [
        "", "Table A's points put our engine at T_IVC 376-395 K (charge air 300 K, partly "
        "cooled EGR, wall heating during induction and hot residual gas), inside Table 2's box, "
        "but need SOIs of -10 to -1 CAD aTDC, outside it, where the `table2` fit extrapolates; "
        "its data set also holds only points inside the engine's limits (250 bar, 15 bar/CAD, "
        "5 MW/m^2), which Table A's EGR-0 conditions exceed at CA50 8. The `operating` box "
        "spans what the cases and cases of the same kind (steps of boost, manifold "
        "temperature, speed, fuelling, "
        "EGR) reach, and is fitted on the CA50 error alone by Levenberg-Marquardt (`dualfuel "
        "calibrate --box operating`): Eqn 22's burn term has no speed in it, and a fit of SOC "
        "and CA50 together misses CA50 by 2 CAD at case 6's 1500 rpm, EGR 0.5 point. Its SOC "
        "split (Eqn 21) is not physical, which the feedforward, inverting Eqn 22 as a whole, "
        "does not use. A case file's `calibration:` key (or the nodes' `calibration` "
        "parameter) selects `operating`, `table2` or `paper`.", "",
        "CA50 prediction error SD / max (CAD) of each fitted set over 300 fresh points (seed 1) "
        "of each box:", "",
        "| coefficients | " + " | ".join(f"{b} box" for b in c["boxes"]) + " |",
        "|---|" + "---|" * len(c["boxes"])]
    for name in c["names"]:
        cells = [f"{c['boxes'][b][name]['ca50_sd']:.3f} / {c['boxes'][b][name]['ca50_max']:.3f}"
                 for b in c["boxes"]]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "The feedforward alone, steady-state error (mean over the last 1 s, CAD) with "
              "each set, in the graph's loop without ROS; target +-1.0 CAD with the default:", "",
              "| case | condition | " + " | ".join(c["names"]) + " |",
              "|---|---|" + "---|" * len(c["names"])]
    worst = 0.0
    for case in c["cases"]:
        for i in range(len(c["steady"][(case, c["names"][0])])):
            values = [c["steady"][(case, n)][i] for n in c["names"]]
            cells = ["n/a" if v is None else f"{v:+.3f}" for v in values]
            lines.append(f"| {case} | {i + 1} | " + " | ".join(cells) + " |")
            own = c["steady"][(case, "operating")][i]
            worst = max(worst, abs(own)) if own is not None else worst
    lines += ["", f"Largest with `operating`: {worst:.3f} CAD - "
              + ("met." if worst <= 1.0 else "NOT met.")]
    return lines


def _late_error(tr: dict) -> np.ndarray:
    ok = np.isfinite(tr["ca50"]) & (tr["time"] >= LATE)
    return (tr["ca50"] - tr["ca50_ref"])[ok]


def _noise_lines(traces: dict) -> list[str]:
    lines = [
        "", "### Noise test with the three controllers", "",
        "Case 1's first condition with CA50 measurement noise of SD 0.5 CAD "
        "(`config/cases/noise.yaml`), each controller driving in its own run; the actual (true) "
        f"CA50 error from {LATE:g} s on (after the start-up, whose first fired cycle misses by "
        "about 5 CAD with any controller). Targets for the combined controller: SD <= "
        f"{NOISE_SD}, mean within +-{MEAN} CAD.", "",
        "| controller | SD (CAD) | mean (CAD) | max abs (CAD) | cycles | paper SD |",
        "|---|---|---|---|---|---|"]
    for controller, tr in traces["noise"].items():
        e = _late_error(tr)
        paper = "0.8512 (all cycles)" if controller == "adaptive" else "n/a"
        lines.append(f"| {controller} | {np.std(e):.4f} | {np.mean(e):+.4f} | "
                     f"{np.max(np.abs(e)):.4f} | {e.size} | {paper} |")
    if "combined" in traces["noise"]:
        e = _late_error(traces["noise"]["combined"])
        ok = np.std(e) <= NOISE_SD and abs(np.mean(e)) <= MEAN
        lines += ["", f"Combined: SD {np.std(e):.4f} CAD, mean {np.mean(e):+.4f} CAD - "
                  + ("met." if ok else "NOT met.")]
    return lines + ["", "![Fig. 8 with the three controllers](figures/fig8_noise.png)"]


def _variability_lines(results: dict, traces: dict) -> list[str]:
    lines = [
        "", "### Cycle-to-cycle variability", "",
        "No sensor noise; ignition and burn variability (SD of the log of each cycle's "
        "multiplier on the ignition delay and on the burn duration) at Case 1's first condition "
        "(`config/cases/variability_low.yaml`, `variability.yaml`). Target: the combined "
        f"controller's CA50 SD at most {VARIABILITY_RATIO} x the feedforward's (open loop: no "
        f"feedback to amplify the variability), mean error within +-{MEAN} CAD; from {LATE:g} s "
        "on.", "",
        "| case | variability | controller | CA50 SD (CAD) | mean error (CAD) | SD / "
        "feedforward's |", "|---|---|---|---|---|---|"]
    verdicts = []
    for name in VARIABILITY_CASES:
        case, _ = results[name]
        level = case.plant.get("ignition_variability", 0.0)
        tr = traces[name]
        ff_sd = float(np.std(_late_error(tr["feedforward"]))) if "feedforward" in tr else None
        for controller, t in tr.items():
            e = _late_error(t)
            ratio = np.std(e) / ff_sd if ff_sd else None
            lines.append(f"| {name} | {level:g} | {controller} | {np.std(e):.4f} | "
                         f"{np.mean(e):+.4f} | " + ("n/a" if ratio is None else f"{ratio:.3f}")
                         + " |")
            if controller == "combined" and ratio is not None:
                ok = ratio <= VARIABILITY_RATIO and abs(np.mean(e)) <= MEAN
                verdicts.append(f"{name}: ratio {ratio:.3f}, mean {np.mean(e):+.4f} CAD - "
                                + ("met" if ok else "NOT met"))
    return lines + ["", "Combined: " + "; ".join(verdicts) + "."]


def _tradeoff_lines(trade: list, quick: bool) -> list[str]:
    d = FilterSettings()
    lines = [
        "", "### Trade-off: noise rejection against settling", "",
        "drift_sd (sqrt(q0), hence the steady gain K) swept; each setting runs the noise test "
        "and case 6 (settling of its second condition after the ramp) in the graph's loop "
        f"without ROS, with rho = {d.model_change_gain:g} (the design) and rho = 0 (a plain "
        "steady-state Kalman filter)." + (" Shortened cases (--quick)." if quick else ""), "",
        "![Trade-off](figures/tradeoff_combined.png)", "",
        "| rho | drift_sd (CAD) | K | noise SD (CAD) | theory sqrt(K r/(2-K)) | noise mean (CAD) "
        "| case 6 settling after the ramp | overshoot (CAD) |",
        "|---|---|---|---|---|---|---|---|"]
    for p in trade:
        s = "not settled" if p["settling_after_ramp"] is None else str(p["settling_after_ramp"])
        lines.append(f"| {p['model_change_gain']:g} | {p['drift_sd']:g} | {p['gain']:.3f} | "
                     f"{p['error_sd']:.4f} | {p['theory_sd']:.4f} | {p['error_mean']:+.4f} | "
                     f"{s} | {p['overshoot']:.3f} |")
    return lines + ["", conflict_text(trade)]


def conflict_text(trade: list) -> str:
    """Say, from the sweep, where the settling and the noise/variability targets conflict."""
    d = FilterSettings()
    design = [p for p in trade if p["model_change_gain"] == d.model_change_gain]
    chosen = next((p for p in design if abs(p["drift_sd"] - d.drift_sd) < 1e-12), None)
    fast = [p for p in trade if p["model_change_gain"] == 0.0
            and p["settling_after_ramp"] is not None and p["settling_after_ramp"] <= SETTLING]
    text = ("Where the targets conflict: a plain Kalman filter (rho = 0) settles case 6 within "
            f"{SETTLING} cycles after the ramp only ")
    if fast:
        k = min(fast, key=lambda p: p["gain"])
        ratio = float(np.sqrt(2.0 / (2.0 - k["gain"])))
        text += (f"from K = {k['gain']:.3f} on, where its noise-test SD is "
                 f"{k['error_sd']:.3f} CAD "
                 f"(target {NOISE_SD}) and white variability is amplified by sqrt(2/(2-K)) = "
                 f"{ratio:.3f} (target {VARIABILITY_RATIO}); the noise target needs K <= 0.4, the "
                 "variability target K <= 0.19.")
    else:
        text += "at none of the swept gains."
    if chosen is not None:
        after = chosen["settling_after_ramp"]
        text += (f" The design's operating-point term keeps K = {chosen['gain']:.3f} at steady "
                 f"state (noise SD {chosen['error_sd']:.3f} CAD) and settles case 6 in "
                 + ("no" if after is None else str(after)) + " cycles after the ramp")
        if after is not None and after > SETTLING:
            text += (f", {after - SETTLING} more than the target: after the ramp the engine's "
                     "EGR is still settling (transport delay 0.1 s, manifold lag 0.15 s), so "
                     "the model error itself keeps changing by up to about 0.1 CAD per cycle; "
                     "a filter fed by the previous cycle's CA50 trails each change by one cycle "
                     "even at K = 1, and no gain choice removes that (the feedforward alone "
                     "takes longer still to reach its own steady state)")
        text += "."
    return text


REALISTIC_CASE = "noise_realistic"
"""config/cases/ case of the noise test with the default (realistic) sensors on every input."""

REALISTIC_TRANSIENT = "case6"
"""Table A case run again with the default sensors (its ``sensors: ideal`` pin removed)."""

MAP_CASE = "map_revisit"
"""config/cases/ case that revisits a condition (EGR 0.2 -> 0.5 -> 0.2 -> 0.5)."""

REALISTIC_SD = 0.15
"""Target: the combined controller's true-CA50 error SD with realistic input sensors, CAD."""

REALISTIC_RATIO = 0.5
"""Target: that SD at most this times the adaptive law's in the same run."""

TABLE4_FOLDER = Path("out/sweeps/table4_closed_loop")
"""Where ``dualfuel sweep config/sweeps/table4_closed_loop.yaml`` writes its results."""

TABLE4_EGR_MINUS_BEFORE = {"feedforward": (3.488, 3), "combined": (3.488, 2),
                          "adaptive": (0.007, 0)}
"""EGR -5 % rows of the same sweep on main before the clipping guard (commit f5fccb1, the same
command): per controller, the largest |steady-state error| (CAD) and the number of conditions
outside +-0.1 CAD (feedforward: +-1.5). Cases 4 and 6 start at EGR 0: the estimate of -0.05 was
rejected with no earlier value, and both model-based controllers held their initial SOI (cases 4
and 6, first condition: -3.488 and -3.248 CAD); the feedforward's third is case 6's second
condition (+2.311 CAD, Eqn 71 with the EGR error at EGR 0.5)."""


def _with_default_sensors(case):
    doc = case_document(case)
    doc.setdefault("plant", {})["sensors"] = {}
    doc["name"] = f"{case.name}_default_sensors"
    return parse_case(doc, case.path)


def realistic_runs(quick: bool = False) -> dict:
    """Run the cases of the report's section on realistic sensors and the map (loop, no ROS).

    ``noise``: controller -> traces of :data:`REALISTIC_CASE`; ``transient``: controller ->
    (case, traces) of :data:`REALISTIC_TRANSIENT` with default sensors; ``map``: "with" /
    "without" -> (case, traces) of :data:`MAP_CASE` with the map and with ``map_rate`` 0.
    """
    from dualfuel_ros.studies.report import shortened
    out = {"noise": {}, "transient": {}, "map": {}}
    noise = load_case(config_path("cases", f"{REALISTIC_CASE}.yaml"))
    transient = _with_default_sensors(load_case(config_path("cases",
                                                            f"{REALISTIC_TRANSIENT}.yaml")))
    if quick:
        noise, transient = shortened(noise), shortened(transient)
    for controller in ("adaptive", "feedforward", "combined"):
        alone = dataclasses.replace(noise, controllers=(controller,), shadow=False)
        out["noise"][controller] = run_loop(alone, controller).traces
        alone = dataclasses.replace(transient, controllers=(controller,), shadow=False)
        out["transient"][controller] = (alone, run_loop(alone, controller).traces)
    revisit = load_case(config_path("cases", f"{MAP_CASE}.yaml"))
    for label, settings in (("with", FilterSettings()), ("without", FilterSettings(map_rate=0.0))):
        tr = run_loop(revisit, "combined", step_options={"combined": {"settings": settings}})
        out["map"][label] = (revisit, tr.traces)
    return out


def table4_rows(folder=TABLE4_FOLDER) -> list[dict]:
    """Return the Table 4 sweep's rows found in ``folder`` (its parts; [] if it has not run)."""
    import json
    rows = []
    for part in sorted(Path(folder, "parts").glob("*.json")):
        rows += json.loads(part.read_text())
    return rows


def render_realistic(runs: dict, table4: list | None = None) -> str:
    """Return the report's sections on realistic sensors, the map and Table 4 (Markdown)."""
    lines = _realistic_lines(runs) + _map_lines(runs["map"])
    lines += _table4_lines(table4_rows() if table4 is None else table4)
    return "\n".join(lines) + "\n"


def _realistic_lines(runs: dict) -> list[str]:
    d = FilterSettings()
    lines = [
        "", "## The three controllers with realistic sensors", "",
        "A case that names no sensor gets production sensors (`engine.sensors.DEFAULT_SENSORS`: "
        "P_IVC 0.02 bar, T_IVC 2 K, the three wideband O2 sensors 0.001 with a 0.1-s response, "
        "each quantised; docs/case_files.md); the paper's cases pin exact ones. The combined "
        "controller conditions each measured input (`InputConditioner`: its noise SD estimated "
        "online, a reading within "
        f"{d.input_gate:g} SDs of the smoothed value averaged with gain {d.input_gain:g}, one "
        "outside taken at once), and only the part of an input's move beyond that band counts as "
        "operating-point motion in the filter's process noise, so input noise no longer raises "
        "its gain. In the graph's loop without ROS (`sim/loop.py`).", "",
        f"### Noise test with realistic sensors (`config/cases/{REALISTIC_CASE}.yaml`)", "",
        "CA50 noise 0.5 CAD and every input at its default sensor, Case 1's first condition, "
        f"each controller driving; true CA50 error from {LATE:g} s on. Targets for the combined "
        f"controller: SD <= {REALISTIC_SD}, <= {REALISTIC_RATIO} x the adaptive law's, mean "
        f"within +-{MEAN} CAD.", "",
        "| controller | SD (CAD) | mean (CAD) | max abs (CAD) |", "|---|---|---|---|"]
    stats = {}
    for controller, tr in runs["noise"].items():
        e = _late_error(tr)
        stats[controller] = (float(np.std(e)), float(np.mean(e)))
        lines.append(f"| {controller} | {np.std(e):.4f} | {np.mean(e):+.4f} | "
                     f"{np.max(np.abs(e)):.4f} |")
    sd, mean = stats["combined"]
    ratio = sd / stats["adaptive"][0]
    verdicts = [f"SD {sd:.4f} CAD ({'met' if sd <= REALISTIC_SD else 'NOT met'})",
                f"{ratio:.3f} x the adaptive law's "
                f"({'met' if ratio <= REALISTIC_RATIO else 'NOT met'})",
                f"mean {mean:+.4f} CAD ({'met' if abs(mean) <= MEAN else 'NOT met'})"]
    lines += ["", "Combined: " + ", ".join(verdicts) + "."]
    if abs(mean) > MEAN:
        lines.append(
            "The mean is set by the start: by 1 s the filter has used about five CA50 readings "
            "of SD 0.5 CAD, and at its steady gain it averages over about 25 cycles, so a 10-s "
            "run's mean error has an SD of about 0.05-0.07 CAD from the CA50 noise alone, plus "
            "the 0.1-CAD SOI resolution's rounding.")
    case, _ = next(iter(runs["transient"].values()))
    lines += ["", "### Case 6 with the default sensors", "",
              f"`{REALISTIC_TRANSIENT}.yaml` without its `sensors: ideal` pin (speed, phi_NG and "
              "EGR ramps at 5 s), each controller driving: steady-state error (mean over the last "
              "second) and the error SD over each condition; settling in a 0.1-CAD band is not "
              "defined under this noise.", "",
              "| controller | condition | steady-state error (CAD) | error SD (CAD) | overshoot "
              "(CAD) |", "|---|---|---|---|---|"]
    for controller, (case, tr) in runs["transient"].items():
        m = run_metrics(tr["time"], tr["ca50"], tr["ca50_ref"], tr["soi"],
                        np.isfinite(tr["ca50"]), case)
        for i, c in enumerate(m["conditions"]):
            sse = c["steady_state_error"]
            cell = "n/a" if sse is None else f"{sse['mean']:+.3f}"
            sdv = c.get("error_sd")
            lines.append(f"| {controller} | {i + 1} | {cell} | "
                         + ("n/a" if sdv is None else f"{sdv:.3f}") + " | "
                         + ("n/a" if c.get("overshoot") is None else f"{c['overshoot']:.3f}")
                         + " |")
    return lines


def _map_lines(runs: dict) -> list[str]:
    d = FilterSettings()
    lines = [
        "", "### The model-error map: a condition revisited", "",
        "The combined controller's offset is a map over speed x EGR (`ModelErrorMap`: 6 x 7 "
        "cells, bilinear, each within +-" f"{d.map_limit:g} CAD) plus the filter's local "
        f"estimate; once the filter's gain is at most {d.map_gain:g}, {d.map_rate:g} of the "
        "local estimate moves into the map each cycle (the sum applied is unchanged). A cell "
        "never learned is 0, the model itself. Parameters `map_rate` (0: no map), `map_limit`, "
        "`map_gain`, `map_freeze` (applied, not learned); `CombinedController.reset_map()`. "
        f"`config/cases/{MAP_CASE}.yaml`: EGR 0.2 -> 0.5 -> 0.2 -> 0.5, exact sensors; with the "
        "map and with `map_rate: 0`.", "",
        "| condition | with the map: overshoot / settled (cycles) "
        "| without: overshoot / settled |",
        "|---|---|---|"]
    metrics = {}
    for label, (case, tr) in runs.items():
        metrics[label] = run_metrics(tr["time"], tr["ca50"], tr["ca50_ref"], tr["soi"],
                                     np.isfinite(tr["ca50"]), case)["conditions"]
    for i in range(len(metrics["with"])):
        cells = []
        for label in ("with", "without"):
            c = metrics[label][i]
            s = "no" if c.get("settling_cycles") is None else str(c["settling_cycles"])
            cells.append(f"{c['overshoot']:.3f} / {s}")
        lines.append(f"| {i + 1} | {cells[0]} | {cells[1]} |")
    back_with, back_without = metrics["with"][2], metrics["without"][2]
    lines += ["", f"The return to EGR 0.2 at 8 s (condition 3) overshoots "
              f"{back_with['overshoot']:.3f} CAD with the map, {back_without['overshoot']:.3f} "
              "without: the map starts from the offset learned at EGR 0.2 in the first 4 s, one "
              "offset for every point applies the one learned at EGR 0.5. The steps up to EGR "
              "0.5 are the same either way (the model error's rise there is followed within the "
              "cycles of the air path's transient)."]
    return lines


def _table4_lines(rows: list) -> list[str]:
    from dualfuel_ros.sweep.run import PERCENTILES
    lines = ["", "## Table 4 in closed loop", "",
             "`dualfuel sweep config/sweeps/table4_closed_loop.yaml` (results in "
             f"`{TABLE4_FOLDER}/`; the Table A cases pin exact sensors, the errors are "
             "Table 4's)."]
    if not rows:
        return lines + ["", "No results found: run the sweep first; this section is then "
                        "filled from its parts."]
    ok = [r for r in rows if not r.get("error")]
    refused = len(rows) - len(ok)
    scenarios = len({r["scenario"] for r in rows})
    lines += ["", f"{scenarios} scenarios found, {len(ok)} rows (scenario x controller x "
              f"condition), {refused} refused runs. |steady-state error| (mean of e over a "
              "condition's last second, CAD) per error and controller:", "",
              "| error | controller | n | " + " | ".join(f"p{p}" for p in PERCENTILES)
              + " | max |", "|---|---|---|" + "---|" * (len(PERCENTILES) + 1)]
    variants = list(dict.fromkeys(r["variant"] for r in ok))
    for variant in variants:
        for controller in ("adaptive", "feedforward", "combined"):
            v = np.array([r["abs_steady_state_error"] for r in ok
                          if r["variant"] == variant and r["controller"] == controller], float)
            v = v[np.isfinite(v)]
            if not v.size:
                continue
            cells = " | ".join(f"{x:.3f}" for x in np.percentile(v, PERCENTILES))
            lines.append(f"| {variant} | {controller} | {v.size} | {cells} | {v.max():.3f} |")
    egr = [r for r in ok if r["variant"] == "egr-0.05"]
    if egr:
        lines += ["", "EGR -5 % rows (an EGR estimate 0.05 low), now and before the clipping "
                  "guard (main at f5fccb1, same sweep):", "",
                  "| controller | largest |steady-state error| now (CAD) | conditions outside "
                  "the band now | before |", "|---|---|---|---|"]
        for controller in ("adaptive", "feedforward", "combined"):
            v = np.array([r["abs_steady_state_error"] for r in egr
                          if r["controller"] == controller], float)
            band = 1.5 if controller == "feedforward" else 0.1
            worst, outside = TABLE4_EGR_MINUS_BEFORE[controller]
            lines.append(f"| {controller} | {np.nanmax(v):.3f} | {int(np.sum(v > band))} "
                         f"(band +-{band:g}) | {worst:.3f}, {outside} outside |")
        first = {}
        for controller in ("feedforward", "combined"):
            first[controller] = ", ".join(
                f"{r['steady_state_error']:+.3f}" for r in egr
                if r["controller"] == controller and r["case"] in ("case4", "case6")
                and r["condition"] == 0)
        lines += ["", "In cases 4 and 6 the engine starts at EGR 0, where the estimate minus "
                  "0.05 is slightly negative: the former guard rejected it with no earlier "
                  "value and the feedforward and combined controllers held their initial SOI "
                  "for the whole first condition (steady-state error -3.488 and -3.248 CAD "
                  "for both). Now the guard clips it to 0 with a warning (at zero EGR the right "
                  "value), so neither holds: cases 4 and 6, first condition, feedforward "
                  f"{first['feedforward']} CAD, combined {first['combined']} CAD."]
    return lines
