"""``dualfuel report``: the paper's results side by side with ours, from runs of the node network.

Runs the calibration (Fig. 4, Table 4), the six cases of Table A for both controllers (Fig. 7),
the noise test (Fig. 8), the six-cylinder balancing case and the combustion-analyzer cases
(``config/cases/analyzer/``) through the ROS graph, then writes ``REPORT.md`` with the paper's
numbers (``config/paper/results.yaml``) beside ours, checks the expected outcome and explains
the differences from the recorded data.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import time
from pathlib import Path

import numpy as np
import yaml

from dualfuel_ros.cases import load_case
from dualfuel_ros.control import registry
from dualfuel_ros.control.combined import FilterSettings
from dualfuel_ros.model import combustion as cm
from dualfuel_ros.model.coefficients import (
    CALIBRATION_FILES,
    load_coefficients,
)
from dualfuel_ros.resources import config_path
from dualfuel_ros.ros.run import run_case, traces_from_bag
from dualfuel_ros.sim import figures as plots
from dualfuel_ros.sim.metrics import ramp_cycles
from dualfuel_ros.studies import (
    analyzer as analyzer_report,
)
from dualfuel_ros.studies import (
    calibration as calibrate,
)
from dualfuel_ros.studies import (
    combined as combined_report,
)
from dualfuel_ros.studies import (
    limits as limits_report,
)
from dualfuel_ros.studies import (
    tradeoff,
)

CASES = ("case1", "case2", "case3", "case4", "case5", "case6")
FIG7 = dict(zip(CASES, "abcdef"))
ADAPTIVE_BAND = 0.1
FEEDFORWARD_BAND = 1.5
SETTLING_TARGET = 5
PAPER_CALIBRATION = "table2"
"""The coefficient set of the paper's reproduction (its two controllers in the case files)."""
SIX_CYLINDER_CASE = ("six_cylinder", "balancing.yaml")
BALANCE_CYCLES = 20
"""Six cylinders: every cylinder within +-0.1 CAD and the CA50 spread <= 0.2 CAD within this many
cycles of the first fired cycle and of each change (adaptive control; issue 13's target)."""


def load_paper_results(path=None) -> list[dict]:
    """Load the paper's reported results (``config/paper/results.yaml`` unless ``path``).

    Returns
    -------
    list of dict
        One entry per case, condition, controller and metric: its ``value`` and the
        ``sentence`` of the paper it was read from.
    """
    return yaml.safe_load(Path(path or config_path("paper", "results.yaml")).read_text())


def paper_value(paper, case, condition, controller, metric):
    """Find the paper's entry for one metric of a condition, or None if the paper gives none.

    Parameters
    ----------
    paper : list of dict
        The entries of :func:`load_paper_results`.
    case : str
        Case name, e.g. ``"case1"`` or ``"noise"``.
    condition : int
        Operating condition, 1 for the first.
    controller, metric : str
        E.g. ``"adaptive"`` and ``"overshoot"``.
    """
    for e in paper:
        if ((e["case"], e["condition"], e["controller"], e["metric"])
                == (case, condition, controller, metric)):
            return e
    return None


def shortened(case, duration=4.0):
    """Compress the case for a quick report: ``duration`` s long, every change at its middle.

    The changes keep their ramps.
    """
    at = duration / 2.0
    changes = tuple(dataclasses.replace(ch, at=at) for ch in case.changes)
    return dataclasses.replace(case, duration=duration, changes=changes)


def _fmt(x, digits=3):
    if x is None:
        return "n/a"
    if isinstance(x, (list, tuple)):
        return f"{x[0]:+.{digits}f} .. {x[1]:+.{digits}f}"
    if isinstance(x, float):
        return f"{x:+.{digits}f}" if digits else f"{x:.0f}"
    return str(x)


def _ours(cond, controller, metric):
    if metric == "steady_state_error":
        sse = cond.get("steady_state_error")
        if not sse:
            return None
        return [sse["min"], sse["max"]] if registry.get(controller).feedback else sse["mean"]
    if metric == "settling_cycles":
        return cond.get("settling_cycles")
    return cond.get(metric)


def feedforward_error_budget(traces, coeffs, condition_end_time):
    """Where the feedforward steady-state error comes from, at the last cycle of a condition.

    The feedforward law makes Eqn 22 with its own inputs (EGR estimate, x_r_mean) equal the
    reference, so CA50 - ref = -(model error), split into: the model's structural error with the
    true inputs, the error of using x_r_mean for the true X_r, and that of the EGR estimate.
    """
    t = traces["time"]
    k = int(np.nonzero(t <= condition_end_time + 1e-9)[0][-1])
    get = {key: float(traces[key][k])
           for key in ("soi", "speed", "phi_ng", "egr", "egr_estimate", "ca50", "ca50_ref")}
    p_ivc, t_ivc, x_r, phi_di = (float(traces[key][k])
                                 for key in ("p_ivc", "t_ivc", "x_r", "phi_di"))
    args = dict(soi=get["soi"], p_ivc=p_ivc, t_ivc=t_ivc, n=get["speed"], phi_ng=get["phi_ng"],
                phi_di=phi_di, coeffs=coeffs)
    true_model = float(cm.ca50(egr=get["egr"], x_r=x_r, **args))
    with_xr_mean = float(cm.ca50(egr=get["egr"], x_r=coeffs.x_r_mean, **args))
    ff_view = float(cm.ca50(egr=min(max(get["egr_estimate"], 0.0), 0.99), x_r=coeffs.x_r_mean,
                            **args))
    return {"error": get["ca50"] - get["ca50_ref"], "model_structure": true_model - get["ca50"],
            "x_r_mean": with_xr_mean - true_model, "egr_estimate": ff_view - with_xr_mean,
            "quantisation": ff_view - get["ca50_ref"], "x_r_true": x_r,
            "x_r_mean_value": coeffs.x_r_mean, "egr_true": get["egr"],
            "egr_est": get["egr_estimate"], "p_ivc": p_ivc, "t_ivc": t_ivc, "soi": get["soi"]}


def egr_settling_time(traces, change, tol=0.01):
    """Return the seconds from the end of ``change``'s ramp until the cylinder's EGR settles.

    Settled: within ``tol`` x max(|final|, 0.05) of its final (last recorded) value from then
    on; 0.0 if it is already settled when the ramp ends.
    """
    t, egr = traces["time"], traces["egr"]
    final = egr[-1]
    outside = np.nonzero(np.abs(egr - final) > tol * max(abs(final), 0.05))[0]
    if outside.size == 0:
        return 0.0
    return max(0.0, float(t[min(outside[-1] + 1, len(t) - 1)] - (change.at + change.ramp)))


QUICK_SENSITIVITY_POINTS = 12
"""Operating points of the analyzer's sensitivity table in a ``--quick`` report (the full
report: :func:`~dualfuel_ros.studies.analyzer.sensitivity`'s default, 40)."""


def run(out_dir="out/report", quick=False, progress=None) -> Path:
    """Produce REPORT.md and the figures in ``out_dir``; returns the report's path."""
    out = Path(out_dir)
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    say = progress.say if progress else (lambda text: None)
    say("calibration (Fig. 4, Table 4)")
    cal = calibrate.run(out / "calibration", n_points=160 if quick else 1054,
                        max_iter=500 if quick else 20000,
                        params_out=out / "calibration" / "model_calibrated.yaml",
                        progress=progress)
    for key, name in (("fig4a", "fig4a_soc_parity.png"), ("fig4b", "fig4b_ca50_parity.png")):
        shutil.copy(cal["figures"][key], figures / name)
    coeffs = load_coefficients(config_path("params", CALIBRATION_FILES[PAPER_CALIBRATION]))
    results, traces = {}, {}
    for name in (*CASES, "noise", *combined_report.VARIABILITY_CASES):
        case = load_case(config_path("cases", f"{name}.yaml"))
        if quick:
            case = shortened(case)
        say(f"{name}: {case.description}")
        res = run_case(case, out / name, progress=progress.step_text if progress else None)
        results[name] = (case, res)
        traces[name] = {c: traces_from_bag(Path(r["bag"])) for c, r in res["runs"].items()}
        if name in FIG7:
            shutil.copy(res["figure"], figures / f"fig7{FIG7[name]}_{name}.png")
    noise_case, noise_res = results["noise"]
    plots.noise_figure(noise_case, traces["noise"], figures / "fig8_noise.png")
    six = load_case(config_path("cases", *SIX_CYLINDER_CASE))
    if quick:
        six = shortened(six)
    say(f"six cylinders: {six.description}")
    six_res = run_case(six, out / six.name, progress=progress.step_text if progress else None)
    shutil.copy(six_res["figure"], figures / "six_cylinders.png")
    results["six_cylinders"] = (six, six_res)
    analyzer_results, analyzer_traces = {}, {}
    for name in analyzer_report.CASES:
        case = load_case(config_path("cases", "analyzer", f"{name}.yaml"))
        if quick:
            case = shortened(case)
        say(f"{case.name}: {case.description}")
        res = run_case(case, out / case.name, progress=progress.step_text if progress else None)
        analyzer_results[name] = (case, res)
        analyzer_traces[name] = {c: traces_from_bag(Path(r["bag"]))
                                 for c, r in res["runs"].items()}
    say("combustion analyzer: sensitivity over Table 2's range (no ROS)")
    sensitivity = analyzer_report.sensitivity(**({"n_points": QUICK_SENSITIVITY_POINTS}
                                                 if quick else {}))
    say("feedforward with each calibration, combined controller's trade-off (no ROS)")
    calibrations = combined_report.calibration_comparison(
        {name: results[name][0] for name in CASES}, quick)
    trade = tradeoff.sweep(results["noise"][0], results["case6"][0], combined_report.DRIFT_SDS,
                           progress=progress)
    plots.tradeoff_figure(trade, FilterSettings().drift_sd, figures / "tradeoff_combined.png",
                          "case 6, condition 2, after the ramp", combined_report.NOISE_SD,
                          combined_report.SETTLING)
    say("unseen cases with the combined controller (no ROS)")
    unseen = combined_report.unseen_runs()
    paper = load_paper_results()
    text = render(results, traces, cal, paper, coeffs, quick, time.perf_counter() - t0)
    text += combined_report.render(traces, results, calibrations, trade, quick, unseen)
    section = analyzer_report.render(analyzer_results, analyzer_traces, figures, sensitivity)
    text += "\n".join(section) + "\n"
    say("realistic sensors, the model-error map (no ROS), Table 4 in closed loop (sweep parts)")
    text += combined_report.render_realistic(combined_report.realistic_runs(quick))
    say("engine limits: Table A's points against CA50, the limit supervisor (no ROS)")
    rows = limits_report.table_a_sweep()
    limits_report.figure(rows, figures / "limits_vs_ca50.png")
    text += "\n".join(limits_report.render(rows, limits_report.supervisor_runs(),
                                            advance=limits_report.advance_runs())) + "\n"
    path = out / "REPORT.md"
    path.write_text(text)
    (out / "report.json").write_text(json.dumps({k: v[1] for k, v in {**results, **{
        c.name: (c, r) for c, r in analyzer_results.values()}}.items()}, indent=2, default=str))
    say(f"wrote {path}")
    return path


def render(results, traces, cal, paper, coeffs, quick, seconds) -> str:
    """Render the paper's part of REPORT.md from the runs of :func:`run`.

    The calibration, the closed-loop cases of Table A beside the paper's numbers, the noise test,
    the six-cylinder run, the expected outcome on our plant and the feedforward error budget.

    Parameters
    ----------
    results : dict
        Per case name, ``(case, what run_case returned)``.
    traces : dict
        Per case name and controller, the traces of :func:`traces_from_bag`.
    cal : dict
        The summary of :func:`calibrate.run`.
    paper : list of dict
        The paper's results (:func:`load_paper_results`).
    coeffs : ModelCoefficients
        The CA50-model coefficients of the paper's two controllers (for the error budget).
    quick : bool
        Whether the runs were shortened (``--quick``).
    seconds : float
        Wall time of the report, s.

    Returns
    -------
    str
        The Markdown text; :func:`run` appends the combined-controller and analyzer sections.
    """
    lines = ["# dualfuel_ros: the paper's results beside ours", "",
             "Generated by `dualfuel report`"
             + (" --quick (shortened runs: not the paper's cases)" if quick else "")
             + f" in {seconds:.0f} s. Every number in the 'ours' columns comes from a run of the "
             "ROS node network (lockstep, one executor) recorded to the rosbag2 under each case's "
             "`bag/` folder; the paper's numbers come from `config/paper/results.yaml`, each with "
             "the sentence it was read from.", "",
             "Our plant is the virtual engine of `dualfuel_ros.engine`, not the authors' GT-ISE "
             "model, so the numbers are expected to differ in detail; the sections below say "
             "where and why, from the recorded data. Metrics follow the package's "
             "`docs/metrics.md`: settling is counted from the start of a change (or the first "
             "fired cycle), inside +-0.1 CAD of the final steady-state error; the steady-state "
             "error is over the last 1 s of a condition (adaptive and combined: min .. max; "
             "feedforward: mean). The paper's two controllers use the `table2` calibration "
             "(`config/params/model_calibrated.yaml`, the case files' `calibration:` key), as the "
             "paper's reproduction; the combined controller uses the default `operating` one "
             "(`config/params/model_operating.yaml`, see its section below, with the feedforward "
             "on it too). The paper has no combined controller, so its column says n/a.",
             "", "## Calibration (Fig. 4 and Table 4)", "",
             "![Fig. 4a](figures/fig4a_soc_parity.png) "
             "![Fig. 4b](figures/fig4b_ca50_parity.png)", ""]
    md = calibrate.render_markdown(cal).split("\n", 2)[2]
    table2 = load_coefficients(config_path("params", CALIBRATION_FILES["table2"]))
    shipped = load_coefficients(cal["params_file"]) == table2
    lines += [md.replace("## ", "### "), "",
              "This is the paper's calibration, over Table 2's box with the SOIs that phase our "
              "engine at CA50 2-14 CAD aTDC (`calibration: table2`; README, Calibration). "
              "The shipped `config/params/model_calibrated.yaml` is "
              + ("identical to the calibration above." if shipped else
                 "NOT identical to the calibration above (a --quick report calibrates on fewer "
                 "points, or the engine changed since the file was written: rerun "
                 "`dualfuel calibrate`)."), ""]
    lines += ["## Closed-loop cases (Table A, Fig. 7)", ""]
    checks, budgets = [], []
    for name in CASES:
        case, res = results[name]
        lines += [f"### {name.capitalize()}: {case.description}", "",
                  "| condition | controller | settling cycles (ours / paper) "
                  "| overshoot CAD (ours / paper) | steady-state error CAD (ours / paper) "
                  "| transient CA50 min .. max (ours / paper) |",
                  "|---|---|---|---|---|---|"]
        for controller, m in res["runs"].items():
            for i, cond in enumerate(m["conditions"]):
                row = [str(i + 1), controller]
                for metric in ("settling_cycles", "overshoot", "steady_state_error"):
                    ours = _ours(cond, controller, metric)
                    pv = paper_value(paper, name, i + 1, controller, metric)
                    p = pv["value"] if pv else None
                    digits = 0 if metric == "settling_cycles" else 3
                    if metric == "settling_cycles":
                        ours_t = "not settled" if ours is None else str(ours)
                        rc = ramp_cycles(case, traces[name][controller], i)
                        if rc and ours is not None:
                            ours_t += f" ({max(ours - rc, 0)} after the {rc}-cycle ramp)"
                        p_t = "n/a" if p is None else f"{p}" + (
                            " after the ramp" if pv.get("after_ramp") else "")
                        row.append(f"{ours_t} / {p_t}")
                    else:
                        row.append(f"{_fmt(ours, digits)} / {_fmt(p, digits)}")
                lo, hi = cond.get("transient_min"), cond.get("transient_max")
                p_lo = paper_value(paper, name, i + 1, controller, "transient_min")
                p_hi = paper_value(paper, name, i + 1, controller, "transient_max")
                ptxt = f"{p_lo['value'] if p_lo else 'n/a'} .. {p_hi['value'] if p_hi else 'n/a'}"
                row.append(f"{lo:.2f} .. {hi:.2f} / {ptxt}" if lo is not None else f"n/a / {ptxt}")
                lines.append("| " + " | ".join(row) + " |")
                checks.append((name, i, controller, cond, case))
        lines += ["", f"![Fig. 7{FIG7[name]}: {name}](figures/fig7{FIG7[name]}_{name}.png)", ""]
    tr = traces["noise"]["adaptive"]
    fired = np.isfinite(tr["ca50"])
    e = (tr["ca50"] - tr["ca50_ref"])[fired]
    late = (tr["ca50"] - tr["ca50_ref"])[fired & (tr["time"] >= 1.0)]
    e_meas = (tr["ca50_measured"] - tr["ca50"])[fired]
    p_sd = paper_value(paper, "noise", 1, "adaptive", "error_sd")["value"]
    p_mx = paper_value(paper, "noise", 1, "adaptive", "error_max")["value"]
    lines += ["", "## Noise test (Fig. 8)", "",
              f"Adaptive controller at Case 1's first condition with CA50 measurement noise "
              f"(measured - actual: SD {np.std(e_meas):.3f} CAD over {e_meas.size} fired "
              "cycles).", "",
              "| quantity | ours | paper |", "|---|---|---|",
              f"| SD of the actual CA50 error (all fired cycles) | {np.std(e):.4f} CAD "
              f"| {p_sd} CAD |",
              f"| max of the actual CA50 error (all fired cycles) | {np.max(np.abs(e)):.4f} CAD "
              f"| {p_mx} CAD |",
              f"| SD / max of the actual CA50 error from 1 s on ({late.size} cycles) | "
              f"{np.std(late):.4f} / {np.max(np.abs(late)):.4f} CAD | n/a |", "",
              "![Fig. 8](figures/fig8_noise.png)", "",
              "We read the paper's \"0.5 CAD uncertainty in CA50 measurement\" as Gaussian noise "
              "with a standard deviation of 0.5 CAD. With the learning rate of Eqn 39 the "
              "observer moves alpha_bar x1 + beta_bar x2 by the whole measured error each cycle, "
              "so the next cycle's actual CA50 error is minus the last measurement's noise (plus "
              "the 0.1-CAD SOI quantisation): its SD equals the sensor's, as ours shows. The "
              "paper's 0.85 CAD is larger than its stated 0.5 CAD, which under the same control "
              "law points to a noise model other than ours (the paper does not state its "
              "distribution); we did not change ours to match.", ""]
    lines += six_cylinder_section(*results["six_cylinders"])
    lines += ["## Expected outcome on our plant", ""]
    for name, i, controller, cond, case in checks:
        if cond.get("steady_state_error") is None:
            lines.append(f"- {name} condition {i + 1} {controller}: no steady-state window "
                         "(run too short)")
            continue
        check = OUTCOME_CHECKS.get(controller, _no_target)
        lines += check(name, i, controller, cond, case, traces[name][controller], coeffs,
                       budgets)
    lines += ["", "## Why our feedforward errors differ from the paper's", "",
              "The feedforward law has no feedback: its steady-state error is minus the error of "
              "Eqn 22 with the inputs the ECU has (the O2-based EGR estimate and x_r_mean for "
              "X_r). From the last cycle of each condition, that error splits into the model's "
              "structural error with the true inputs, the residual-fraction term and the "
              "EGR-estimate term (CAD; positive = the model predicts CA50 later than the engine, "
              "so the engine ends up early):", "",
              "| case | condition | CA50 - ref | model structure | x_r_mean vs X_r "
              "| EGR estimate | T_IVC K | SOI CAD |", "|---|---|---|---|---|---|---|---|"]
    for name, i, b in budgets:
        lines.append(f"| {name} | {i + 1} | {b['error']:+.3f} | {b['model_structure']:+.3f} "
                     f"| {b['x_r_mean']:+.3f} (X_r {b['x_r_true']:.4f}) "
                     f"| {b['egr_estimate']:+.3f} | {b['t_ivc']:.1f} | {b['soi']:+.1f} |")
    lines += ["", "The structural part dominates. Eqn 22 assumes a polytropic compression with "
              "one exponent, P and T frozen at SOI during the ignition delay and a single-Wiebe "
              "burn whose duration does not depend on the delay; our engine loses heat to the "
              "walls with a temperature-dependent gamma, keeps compressing during the delay, and "
              "burns a premixed share that grows with the delay. How large the resulting error is "
              "depends on where the operating point lies: Table A's conditions give our engine a "
              "T_IVC near 349 K (intake manifold 300 K plus wall heating and residual gas) and "
              "SOIs between -11 and -1 CAD aTDC, outside Table 2's box (T_IVC 372-409 K, SOI -20 "
              "to -10), so the `table2` calibration used here is extrapolating. The `operating` "
              "calibration (the default, fitted over the range the engine reaches: the combined "
              "controller's section below) leaves what is Eqn 22's structure, chiefly a burn term "
              "without speed. The paper's GT-ISE engine will have put its Table A points "
              "elsewhere in (or inside) Table 2's box, which is why its errors have other values "
              "and signs. We did not tune the engine toward the paper's numbers.", ""]
    return "\n".join(lines) + "\n"


def _adaptive_outcome(name, i, controller, cond, case, tr, coeffs, budgets) -> list[str]:
    """Check the adaptive law's condition ``i``: the +-ADAPTIVE_BAND band and the settling."""
    sse = cond["steady_state_error"]
    ok_band = -ADAPTIVE_BAND <= sse["min"] and sse["max"] <= ADAPTIVE_BAND
    settle = cond.get("settling_cycles")
    rc = ramp_cycles(case, tr, i)
    ok_settle = settle is not None and settle <= SETTLING_TARGET + rc
    lines = [f"- {name} condition {i + 1} adaptive: steady-state error "
             f"{_fmt([sse['min'], sse['max']])} CAD "
             f"{'inside' if ok_band else 'OUTSIDE'} +-{ADAPTIVE_BAND}; settled in "
             f"{settle if settle is not None else 'no'} cycles"
             + (f" ({max(settle - rc, 0)} after the {rc}-cycle ramp)"
                if rc and settle is not None else "")
             + (" - met" if ok_band and ok_settle else " - NOT met")]
    if not ok_settle:
        lines.append("  " + _adaptive_settling_reason(case, tr, i, settle, rc))
    return lines


def _feedforward_outcome(name, i, controller, cond, case, tr, coeffs, budgets) -> list[str]:
    """Check the feedforward law's condition ``i`` (+-FEEDFORWARD_BAND); add its error budget."""
    sse = cond["steady_state_error"]
    ok = abs(sse["mean"]) <= FEEDFORWARD_BAND
    lines = [f"- {name} condition {i + 1} feedforward: steady-state error "
             f"{sse['mean']:+.3f} CAD {'inside' if ok else 'OUTSIDE'} "
             f"+-{FEEDFORWARD_BAND}" + (" - met" if ok else " - NOT met")]
    end = case.change_times()[i] if i < len(case.changes) else case.duration
    b = feedforward_error_budget(tr, coeffs, end)
    budgets.append((name, i, b))
    if not ok:
        lines.append("  " + _budget_text(b))
    return lines


def _combined_outcome(name, i, controller, cond, case, tr, coeffs, budgets) -> list[str]:
    """Check the combined law's condition ``i`` against its targets (combined_report)."""
    return [combined_report.condition_check(name, i, cond, case, tr)]


def _no_target(name, i, controller, cond, case, tr, coeffs, budgets) -> list[str]:
    """Say that the report sets no target for ``controller`` (never another's verdict)."""
    sse = cond["steady_state_error"]
    settle = cond.get("settling_cycles")
    return [f"- {name} condition {i + 1} {controller}: steady-state error "
            f"{_fmt([sse['min'], sse['max']])} CAD, settled in "
            f"{settle if settle is not None else 'no'} cycles - no target is set for this "
            "controller"]


OUTCOME_CHECKS = {"adaptive": _adaptive_outcome, "feedforward": _feedforward_outcome,
                  "combined": _combined_outcome}
"""The report's expected-outcome check of each controller that has targets (the paper's for its
two laws, the combined law's own); any other registered controller gets :func:`_no_target`."""


def six_cylinder_section(case, res) -> list[str]:
    """Write the REPORT.md lines of the six-cylinder run.

    Spreads, per-cylinder steady-state errors, the balancing target and the figure.
    """
    seed = case.cylinder_variation.get("seed", 0)
    lines = ["## Six cylinders: cylinder-to-cylinder variation", "",
             f"{case.description}. The Table 1 engine with its six cylinders (firing order "
             "1-5-3-6-2-4) and the default deviations of "
             f"`dualfuel_ros.engine.multicylinder.VARIATION` (seed {seed}: injector timing, "
             "pilot quantity, compression ratio, EGR and gas maldistribution, wall temperature); "
             "one controller node per cylinder in namespace `/cyl<i>`, one shared EGR estimator. "
             "CA50 spread: max - min over the cylinders of their steady-state mean CA50; IMEP "
             "spread: max - min of the steady-state mean IMEPs, % of their mean; balanced: every "
             "cylinder within +-0.1 CAD of the reference and the spread within 0.2 CAD from that "
             "cycle to the end of the condition.", "",
             "| controller | condition | CA50 spread CAD | IMEP spread % | steady-state error of "
             "each cylinder 1..6, mean CAD | worst min .. max CAD | balanced after (cycles) |",
             "|---|---|---|---|---|---|---|"]
    verdicts = []
    for controller, m in res["runs"].items():
        for i, c in enumerate(m["engine"]["conditions"]):
            errs = [cm["conditions"][i]["steady_state_error"] for cm in m["cylinders"].values()]
            if c["ca50_spread"] is None or not all(errs):
                lines.append(f"| {controller} | {i + 1} | n/a | n/a | n/a | n/a | n/a |")
                continue
            means = " / ".join(f"{e['mean']:+.3f}" for e in errs)
            worst = f"{min(e['min'] for e in errs):+.3f} .. {max(e['max'] for e in errs):+.3f}"
            bal = c["balanced_cycles"]
            spread = f"{c['ca50_spread']:.3f}"
            lines.append(f"| {controller} | {i + 1} | {spread} | {c['imep_spread_pct']:.1f} | "
                         f"{means} | {worst} | {'never' if bal is None else bal} |")
            if registry.get(controller).feedback:
                ok = bal is not None and bal <= BALANCE_CYCLES
                verdicts.append(f"- {controller}, condition {i + 1}: balanced after "
                                f"{'no' if bal is None else bal} cycles (target <= "
                                f"{BALANCE_CYCLES}), CA50 spread {spread} CAD"
                                + (" - met" if ok else " - NOT met"))
            else:
                verdicts.append(f"- {controller}, condition {i + 1}: CA50 spread {spread} CAD (no "
                                "feedback: one model for every cylinder, so each cylinder's "
                                "deviations show)")
    lines += ["", *verdicts, "",
              "The IMEP spread stays with every controller: SOI moves CA50, not the fuel each "
              "cylinder receives (pilot-quantity error and gas maldistribution).", "",
              "![Six cylinders: per-cylinder CA50 and spread](figures/six_cylinders.png)", ""]
    return lines


def _budget_text(b) -> str:
    return (f"Why: the calibrated Eqn 22 misses this point by {-b['error']:+.3f} CAD as the ECU "
            f"sees it - {b['model_structure']:+.3f} CAD of structural model error with the true "
            f"inputs (T_IVC {b['t_ivc']:.1f} K, SOI {b['soi']:+.1f} CAD: outside Table 2's "
            f"calibration ranges), "
            f"{b['x_r_mean']:+.3f} CAD from using x_r_mean = {b['x_r_mean_value']:.4f} for X_r = "
            f"{b['x_r_true']:.4f}, and {b['egr_estimate']:+.3f} CAD from the EGR estimate "
            f"({b['egr_est']:.4f} for {b['egr_true']:.4f}).")


def _adaptive_settling_reason(case, traces, i, settle, rc) -> str:
    if i == 0:
        return ("Why: the observer starts from alpha_bar, beta_bar of Eqns 24-25 at a nominal "
                "point, and the two motored cycles have filled the EGR loop with air, which the "
                "intake manifold (time constant 0.15 s) flushes out over about a second: the "
                "engine itself drifts while the one-step observer follows it a cycle behind.")
    ch = case.changes[i - 1]
    drift = egr_settling_time(traces, ch) if "egr" in ch.values else 0.0
    text = ("Why: settling is counted from the start of the change, and the plant keeps changing "
            f"after the {ch.ramp:g}-s ramp")
    if drift > 0:
        text += (f": the cylinder's EGR settles {drift:.2f} s after the ramp ends (EGR loop "
                 "transport delay 0.1 s, manifold lag 0.15 s), and its O2 composition later "
                 "still, so alpha of Eqn 24 keeps moving and the one-step observer (Eqns 40-41) "
                 "trails it by a cycle, as the paper's Case 4 also shows (about 10 cycles)")
    return text + "."

