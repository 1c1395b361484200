"""``dualfuel calibrate``: the paper's calibration workflow against the virtual engine.

1. A seeded data set of steady-state points over Table 2's ranges from the plant (Latin
   hypercube), saved as CSV, or the user's own CSV with the same columns.
2. Fits of Eqn 22's coefficients by batch gradient descent on the CA50 RMSE (Fig. 3) and by
   Levenberg-Marquardt, on the training share; errors on the held-out share.
3. The calibrated ROS parameter file, the parity plots of Fig. 4, Table 4's measurement-error
   study and the error of the paper's Table 3 coefficients on our engine.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from dualfuel_ros.engine.description import DEFAULT_ENGINE, load_engine
from dualfuel_ros.engine.plant import steady_state
from dualfuel_ros.model import fitting as cal
from dualfuel_ros.model.coefficients import (
    CALIBRATION_FILES,
    COEFFICIENT_NAMES,
    PAPER_TABLE3,
    save_coefficients,
)
from dualfuel_ros.resources import config_path

TABLE2_RANGES = {
    "speed_rpm": (1200.0, 1500.0),
    "t_ivc_k": (372.56, 408.87),
    "p_ivc_bar": (2.85, 4.37),
    "phi_di": (0.2, 0.5),
    "phi_ng": (0.2, 0.7),
    "egr": (0.0, 0.5),
    "soi_cad": (-20.0, -10.0),
}
"""The paper's Table 2: ranges of the 1054 calibration simulations."""

OPERATING_RANGES = {
    "speed_rpm": (1100.0, 1600.0),
    "t_ivc_k": (365.0, 420.0),
    "p_ivc_bar": (2.5, 3.6),
    "phi_di": (0.2, 0.5),
    "phi_ng": (0.2, 0.7),
    "egr": (0.0, 0.5),
    "soi_cad": (-14.0, 2.0),
}
"""The operating range our engine actually reaches in Table A's cases and in cases of the same
kind. Table A's intake manifold at 300 K gives T_IVC of 376-395 K (the partly cooled EGR, the
wall heating during induction and the hot residual gas, engine.gas_exchange), inside Table 2's
box; the box reaches 11 K lower and 11 K higher for manifold temperatures and loads around Table
A's (the drive cycle's 305-330 K manifold). Boost 1.5-2.6 bar gauge gives P_IVC 2.5-3.6 bar. The
SOIs that put CA50 at 6-12 CAD aTDC over these points lie between -14 and +2 CAD aTDC (Table A's
between -10 and -1), not Table 2's -20 to -10. Speed, fuelling and EGR keep Table 2's ranges,
widened by 100 rpm each way for speed steps."""

TABLE2_ENGINE_RANGES = {**TABLE2_RANGES, "soi_cad": (-20.0, 6.0)}
"""Table 2's box as the paper's procedure samples it on OUR engine: the SOI range reaches from
Table 2's -20 to +6 CAD aTDC, and only the SOIs whose CA50 lands in :data:`TABLE2_CA50_WINDOW`
are kept (``generate_dataset(ca50_window=...)``). The paper's Table 2 gives the ranges of its
simulations; its -20 to -10 CAD are the SOIs that phase ITS engine, not ours: over Table 2's
box with them, 6135 of our engine's 7302 points that are not too rich go beyond the 250 bar
limit, and those inside it put CA50 at -4.6 to +7.3 CAD aTDC (1st-99th percentile, median
+1.5), while Table A's cases run at SOI -10 to -1 for CA50 8. With the window the kept SOIs
span -16.6 to +4.6 CAD (neither bound of the SOI range binds). Measured with
``generate_dataset(1054, 0, ranges=...)`` and its ``"dropped"`` counts."""

TABLE2_CA50_WINDOW = (2.0, 14.0)
"""CA50 window (CAD aTDC) of the ``table2`` data set: the phasing the engine is run at, around
the cases' references (8 in Table A, 2-12 in the limits case) up to the retard a limit
supervisor asks for; beyond it the engine is not operated."""

CALIBRATIONS = {
    "table2": {"ranges": TABLE2_ENGINE_RANGES, "ca50_window": TABLE2_CA50_WINDOW,
               "file": CALIBRATION_FILES["table2"],
               "method": "gradient-descent", "objective": "ca50"},
    "operating": {"ranges": OPERATING_RANGES, "file": CALIBRATION_FILES["operating"],
                  "method": "levenberg-marquardt", "objective": "ca50"},
}
"""Named calibrations: the box their data set spans (and, for ``table2``, the CA50 window its
points must land in), the shipped parameter file each writes (``config/params/<file>``) and the
fit written to it. ``table2`` reproduces the paper's calibration: Table 2's box sampled where our
engine runs (:data:`TABLE2_ENGINE_RANGES`), batch gradient descent on the CA50 RMSE (the paper's
Fig. 3 and its stated objective), 20000 iterations. ``operating`` is the nodes' default: the
operating box, CA50 error by Levenberg-Marquardt. Both fit the CA50 error alone because the
feedforward law inverts Eqn 22 as a whole, and Eqn 22's burn term has no speed in it while our
engine's burn duration in CAD grows with speed and dilution: a fit of SOC and CA50 errors
together (``--objective soc+ca50``) keeps the SOC split (Eqn 21) physical (held-out SOC SD
0.22 CAD) but its feedforward misses Table A case 6's second point (1500 rpm, EGR 0.5) by
+2.03 CAD even on the windowed data set (the CA50 fit: +1.13, every other condition within
0.51). The price of the CA50 objective is an SOC split that is not physical (the ignition term
absorbs part of the burn: held-out SOC error SD 1.25 CAD against the paper's 0.30).
``paper`` (model_paper.yaml, Table 3 exactly) is not fitted."""


PAPER_ERRORS = {"soc_sd": 0.2999, "soc_max": 1.4852, "ca50_sd": 0.5317, "ca50_max": 2.1902}
"""The paper's Fig. 4 prediction errors with Table 3, CAD."""

PAPER_TABLE4 = [
    ("No error", "-", 0.5317, 2.1902),
    ("P_IVC", "+0.05 bar", 0.5199, 2.2831), ("P_IVC", "-0.05 bar", 0.5493, 2.2530),
    ("T_IVC", "+5 K", 0.5140, 2.3048), ("T_IVC", "-5 K", 0.5570, 2.3273),
    ("EGR", "+5 %", 0.5533, 2.3861), ("EGR", "-5 %", 0.5206, 2.4774),
    ("phi_DI", "+10 %", 0.5328, 2.7210), ("phi_DI", "-10 %", 0.5700, 2.6293),
    ("phi_NG", "+10 %", 0.5362, 2.1428), ("phi_NG", "-10 %", 0.5273, 2.2416),
    ("X_r", "+0.03", 0.5341, 2.0857), ("X_r", "-0.03", 0.5313, 2.2951),
]
"""The paper's Table 4 (SD, max of the CA50 prediction error, CAD)."""


MAX_DRAW_ROUNDS = 60
"""Latin-hypercube draws of ``n_points`` each that :func:`generate_dataset` may use to replace
the points it drops (beyond the limits, or phi_DI + phi_NG > 1)."""


def generate_dataset(n_points: int = 1054, seed: int = 0, batch: int = 128, progress=None,
                     ranges: dict | None = None, limits: dict | None = None,
                     engine: str = DEFAULT_ENGINE, ca50_window: tuple | None = None) -> dict:
    """Steady-state plant data at ``n_points`` seeded Latin-hypercube points over ``ranges``.

    ``ranges`` defaults to Table 2's (:data:`TABLE2_RANGES`). A point is dropped when its total
    equivalence ratio phi_DI + phi_NG exceeds 1 (more fuel than the air burns: the engine is
    not run there), when it does not ignite, or when its cycle goes beyond any of ``limits``
    (default: the Table 1 engine file's, ``config/engines/table1.yaml``: peak pressure,
    pressure-rise rate, ringing intensity); further draws (seeds ``seed`` + 1, ...) replace the
    dropped points until ``n_points`` are kept or :data:`MAX_DRAW_ROUNDS` draws are used.
    With ``ca50_window`` (lo, hi), CAD aTDC, a point whose CA50 lies outside it is dropped too
    (counted under ``"ca50_window"``): the SOI is then drawn over a wide range and the kept SOIs
    are those that phase the engine where it is run (:data:`TABLE2_ENGINE`).
    The counts are returned under ``"dropped"`` (not a data column). ``engine`` is the engine
    file the plant runs (geometry, wall temperature, limits).
    """
    from scipy.stats import qmc  # here, not at import: scipy.stats takes ~1.5 s CPU to import

    from dualfuel_ros.engine import limits as lim
    from dualfuel_ros.engine.description import load_engine

    ranges = ranges or TABLE2_RANGES
    desc = load_engine(engine)
    limits = lim.check_limits(limits, base=desc.limits)
    names = list(ranges)
    lo = np.array([ranges[k][0] for k in names])
    hi = np.array([ranges[k][1] for k in names])
    kept = {k: [] for k in cal.DATA_COLUMNS}
    counts = {"generated": 0, "phi_total": 0, "no_ignition": 0,
              **{name: 0 for name in lim.LIMIT_NAMES}, "ca50_window": 0, "kept": 0,
              "unused": 0}
    n_kept = 0
    for draw in range(MAX_DRAW_ROUNDS):
        u = qmc.LatinHypercube(d=len(names), seed=seed + draw).random(n_points)
        x = {k: v for k, v in zip(names, (lo + u * (hi - lo)).T)}
        for start in range(0, n_points, batch):
            sl = slice(start, start + batch)
            st = steady_state(x["speed_rpm"][sl], x["p_ivc_bar"][sl], x["t_ivc_k"][sl],
                              x["phi_di"][sl], x["phi_ng"][sl], x["egr"][sl], x["soi_cad"][sl],
                              desc.geometry, t_wall=desc.wall_temperature)
            counts["generated"] += len(st["soc"])
            rich = x["phi_di"][sl] + x["phi_ng"][sl] > 1.0
            dead = ~(np.isfinite(st["soc"]) & np.isfinite(st["ca50"])) & ~rich
            bad = rich | dead
            counts["phi_total"] += int(rich.sum())
            counts["no_ignition"] += int(dead.sum())
            for name in lim.LIMIT_NAMES:   # each point counted under its first reason
                over = ~bad & (st[name] > limits[name])
                counts[name] += int(over.sum())
                bad |= over
            if ca50_window is not None:
                outside = ~bad & ((st["ca50"] < ca50_window[0]) | (st["ca50"] > ca50_window[1]))
                counts["ca50_window"] += int(outside.sum())
                bad |= outside
            valid = np.flatnonzero(~bad)
            ok = valid[:max(n_points - n_kept, 0)]
            counts["unused"] += len(valid) - len(ok)   # valid, beyond the n_points needed
            for k in names:
                kept[k].append(x[k][sl][ok])
            kept["x_r"].append(st["x_r"][ok])
            kept["soc_cad"].append(st["soc"][ok])
            kept["ca50_cad"].append(st["ca50"][ok])
            n_kept += len(ok)
            if progress:
                progress.step("plant data set", n_kept, n_points)
        if n_kept >= n_points:
            break
    data = {k: np.concatenate(v) for k, v in kept.items()}
    counts["kept"] = n_kept
    data["dropped"] = {**counts, "limits": limits,
                       "window": None if ca50_window is None else list(ca50_window)}
    return data


def user_data_warnings(data: dict) -> list[str]:
    """Warnings about a user's calibration points outside the engine's operating envelope.

    A user's data set is fitted as given, never filtered: rows with phi_DI + phi_NG > 1 are
    counted in a warning (the limit quantities are not columns of the CSV).
    """
    rich = np.flatnonzero(np.asarray(data["phi_di"]) + np.asarray(data["phi_ng"]) > 1.0)
    if not rich.size:
        return []
    rows = ", ".join(str(int(i) + 2) for i in rich[:5]) + (", ..." if rich.size > 5 else "")
    return [f"{rich.size} of {len(data['phi_di'])} points have phi_di + phi_ng > 1 (CSV lines "
            f"{rows}); they are fitted as given (a user's data set is never filtered)"]


def _fmt_table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


FIT_METHODS = {"gradient-descent": cal.fit_gradient_descent,
               "levenberg-marquardt": cal.fit_levenberg_marquardt}


def run(out_dir, data_csv=None, n_points=1054, seed=0, holdout=0.2, params_out=None,
        method=None, objective=None, max_iter=20000, progress=None, box="table2",
        engine=DEFAULT_ENGINE, compare=True) -> dict:
    """Calibrate the CA50 model (Eqn 22) on a data set and write the parameter file.

    The data set is generated on the virtual engine over the ranges of ``box`` (or read from
    ``data_csv``), split into fitted and held-out points, and fitted with every method and
    objective; the summary is written to ``out_dir/calibration.json`` and
    ``out_dir/calibration.md`` beside the data set and the Fig. 4 parity figures.

    Both methods are fitted with both objectives (:data:`cal.OBJECTIVES`) for the comparison
    table (``compare``); the parameter file (default: the shipped file of calibration ``box``, see
    :data:`CALIBRATIONS`) gets the fit of ``method`` with ``objective`` (default: the box's).
    ``box`` names the ranges of the generated data set, ``engine`` the engine file: the plant
    that generates the data runs it, and the model is fitted with its nominal geometry.

    Parameters
    ----------
    out_dir : path
        Directory for the data set, figures, ``calibration.json`` and ``calibration.md``.
    data_csv : path, optional
        A data set to fit instead of generating ``n_points`` with ``seed``.
    holdout : float
        Fraction of the points held out of the fit to measure the prediction errors.
    params_out : path, optional
        Parameter file to write instead of the box's shipped one.
    max_iter : int
        Iteration limit of gradient descent.
    progress : Progress, optional
        Receives the progress of the data set and the fits.
    compare : bool
        Fit every method with every objective for the comparison table (default). False fits
        only the one written to the parameter file: the same fit of the same data, so the same
        coefficients (test_calibration's check of the shipped files).

    Returns
    -------
    dict
        The summary written to ``calibration.json``: data source, per method and objective the
        fitted coefficients and their errors (fitted, held-out and all points), the paper's
        errors, the Table 4 study, timings (s) and the figures.

    Raises
    ------
    ValueError
        For an unknown ``box``, ``method`` or ``objective``, or too few points to fit.
    """
    from dualfuel_ros.sim import figures as plots

    if box not in CALIBRATIONS:
        raise ValueError(f"box={box!r} must be one of {', '.join(CALIBRATIONS)}")
    spec = CALIBRATIONS[box]
    ranges, shipped_file = spec["ranges"], spec["file"]
    method = method or spec["method"]
    objective = objective or spec["objective"]
    if method not in FIT_METHODS:
        raise ValueError(f"method={method!r} must be one of {', '.join(FIT_METHODS)}")
    if objective not in cal.OBJECTIVES:
        raise ValueError(f"objective={objective!r} must be one of {', '.join(cal.OBJECTIVES)}")
    geometry = load_engine(engine).geometry
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    timings = {}
    t0 = time.perf_counter()
    if data_csv is None:
        window = spec.get("ca50_window")
        data = generate_dataset(n_points, seed, progress=progress, ranges=ranges, engine=engine,
                                ca50_window=window)
        dropped = data.pop("dropped")
        csv_path = cal.write_dataset(data, out_dir / "calibration_data.csv")
        where = "Table 2" if box == "table2" else f"the {box} box"
        if window:
            lo, hi = ranges["soi_cad"]
            where += (f" (SOI {lo:g} to {hi:g} CAD, kept where CA50 is within "
                      f"{window[0]:g}-{window[1]:g} CAD aTDC)")
        source = (f"virtual engine, {len(data['soc_cad'])} Latin-hypercube points over {where}, "
                  f"seed {seed}")
    else:
        data = cal.read_dataset(data_csv)
        csv_path = Path(data_csv)
        source = f"user data {csv_path} ({len(data['soc_cad'])} points)"
        dropped = None
        warnings = user_data_warnings(data)
        for w in warnings:
            if progress:
                progress.say(f"warning: {w}")
            else:
                print(f"warning: {w}", file=sys.stderr)
    timings["data_s"] = time.perf_counter() - t0
    n = len(data["soc_cad"])
    train_idx, test_idx = cal.split_holdout(n, holdout, seed)
    if len(train_idx) < 2 * len(COEFFICIENT_NAMES):
        raise ValueError(f"{len(train_idx)} training points are too few to fit "
                         f"{len(COEFFICIENT_NAMES)} coefficients")
    train, test = cal.subset(data, train_idx), cal.subset(data, test_idx)
    x_r_mean = float(np.mean(train["x_r"]))
    if progress:
        progress.say(f"{n} points: {len(train_idx)} to fit, {len(test_idx)} held out")
    fits, methods = {}, {}
    order = [(objective, method)] + [(o, m) for o in cal.OBJECTIVES for m in FIT_METHODS
                                      if compare and (o, m) != (objective, method)]
    for obj, name in order:
        key = f"{name}/{obj}"
        if progress:
            progress.say(f"fitting {key}")
        report = (lambda it, r, k=key: progress.say(f"{k} iteration {it}: RMSE {r:.4f} CAD")) \
            if progress else None
        t0 = time.perf_counter()
        kwargs = {"max_iter": max_iter, "progress": report} if name == "gradient-descent" else {}
        try:
            fit = FIT_METHODS[name](train, PAPER_TABLE3, obj, geometry=geometry, **kwargs)
            coeffs = fit.coeffs.__class__(**{**fit.coeffs.as_dict(), "x_r_mean": x_r_mean})
        except ValueError as exc:   # left the coefficients' valid range (e.g. k_c <= 1)
            if (obj, name) == (objective, method):
                raise
            timings[f"{key}_s"] = time.perf_counter() - t0
            methods[key] = {"method": name, "objective": obj, "failed": str(exc)}
            if progress:
                progress.say(f"{key}: no valid coefficient set ({exc})")
            continue
        timings[f"{key}_s"] = time.perf_counter() - t0
        fits[key] = coeffs
        methods[key] = {"method": fit.method, "objective": obj, "iterations": fit.iterations,
                        "train_rmse": fit.rmse,
                        "train": cal.prediction_errors(train, coeffs, geometry),
                        "holdout": (cal.prediction_errors(test, coeffs, geometry)
                                    if len(test_idx) else None),
                        "all": cal.prediction_errors(data, coeffs, geometry),
                        "coefficients": coeffs.as_dict(),
                        "seconds": timings[f"{key}_s"]}
    methods["paper-table3"] = {"method": "paper's Table 3 (no fit)", "objective": "-",
                               "all": cal.prediction_errors(data, PAPER_TABLE3, geometry),
                               "coefficients": PAPER_TABLE3.as_dict()}
    chosen_key = f"{method}/{objective}"
    chosen = fits[chosen_key]
    params_out = Path(params_out) if params_out else config_path("params", shipped_file)
    stats = methods[chosen_key]["holdout"] or methods[chosen_key]["all"]
    save_coefficients(chosen, params_out, comment=(
        "CA50 model (Eqn 22) calibrated by `dualfuel calibrate`: "
        f"{methods[chosen_key]['method']}, "
        f"objective {objective}.\n"
        f"Data: {source}; {len(test_idx)} points held out.\n"
        f"Held-out errors: CA50 SD {stats['ca50_sd']:.4f} CAD, "
        f"max {stats['ca50_max']:.4f} CAD; "
        f"SOC SD {stats['soc_sd']:.4f} CAD, max {stats['soc_max']:.4f} CAD.\n"
        "Units: pressure bar, temperature K, speed rpm, fractions 0-1, angles CAD.\n"
        "x_r_mean is the mean residual gas fraction of the fitted points."))
    if progress:
        progress.say(f"wrote {params_out}; Table 4 study and figures")
    table4 = cal.measurement_error_study(data, chosen, geometry)
    soc_pred, ca50_pred = cal.predict(data, chosen, geometry)
    label = f"{methods[chosen_key]['method']}, objective {objective}"
    figs = {"fig4a": plots.parity(data["soc_cad"], soc_pred, "SOC",
                                  out_dir / "fig4a_soc_parity.png",
                                  f"Eqn 21 ({label}) vs virtual engine"),
            "fig4b": plots.parity(data["ca50_cad"], ca50_pred, "CA50",
                                  out_dir / "fig4b_ca50_parity.png",
                                  f"Eqn 22 ({label}) vs virtual engine")}
    summary = {"box": box, "engine": str(engine), "ranges": ranges, "source": source,
               "csv": str(csv_path), "points": n, "holdout_points": int(len(test_idx)),
               "dropped": dropped, "warnings": [] if data_csv is None else warnings,
               "params_file": str(params_out), "written": chosen_key, "methods": methods,
               "paper_errors": PAPER_ERRORS, "table4": table4,
               "table4_paper": [dict(source=s, error=e, sd=sd, max=mx)
                                for s, e, sd, mx in PAPER_TABLE4],
               "timings": timings, "figures": {k: str(v) for k, v in figs.items()}}
    (out_dir / "calibration.json").write_text(json.dumps(summary, indent=2))
    (out_dir / "calibration.md").write_text(render_markdown(summary))
    return summary


def render_markdown(summary: dict) -> str:
    """Render the calibration summary of :func:`run` as Markdown.

    Two tables: the prediction errors of every method and objective beside the paper's, and
    Table 4 (CA50 error with one measurement error at a time) beside the paper's.

    Parameters
    ----------
    summary : dict
        What :func:`run` returned.

    Returns
    -------
    str
        The text of ``calibration.md``.
    """
    p = summary["paper_errors"]
    rows = []
    for key, m in summary["methods"].items():
        if m.get("failed"):
            rows.append([m["method"], m["objective"], "-", "no valid set: " + m["failed"],
                         "", "", ""])
            continue
        for part in ("train", "holdout", "all"):
            e = m.get(part)
            if e:
                rows.append([m["method"], m["objective"], part, f"{e['soc_sd']:.4f}",
                             f"{e['soc_max']:.4f}", f"{e['ca50_sd']:.4f}", f"{e['ca50_max']:.4f}"])
    rows.append(["paper (GT-ISE, Table 3)", "CA50", "all 1054", f"{p['soc_sd']:.4f}",
                 f"{p['soc_max']:.4f}", f"{p['ca50_sd']:.4f}", f"{p['ca50_max']:.4f}"])
    err = _fmt_table(["coefficients", "objective", "points", "SOC error SD", "SOC error max",
                      "CA50 error SD", "CA50 error max"], rows)
    paper4 = {(r["source"], i): r for i, r in enumerate(summary["table4_paper"])}
    t4 = []
    for i, r in enumerate(summary["table4"]):
        pr = paper4.get((r["source"], i))
        t4.append([r["source"], r["error"], f"{r['sd']:.4f}", f"{r['max']:.4f}",
                   f"{pr['sd']:.4f}" if pr else "", f"{pr['max']:.4f}" if pr else ""])
    t4_text = _fmt_table(["error source", "error value", "SD ours", "max ours", "SD paper",
                          "max paper"], t4)
    d = summary.get("dropped")
    if d:
        lim = d["limits"]
        kept = (f"Generated {d['generated']} points, kept {d['kept']}; dropped "
                f"{d['phi_total']} with phi_DI + phi_NG > 1, {d['no_ignition']} without "
                f"ignition, {d['p_max']} beyond p_max {lim['p_max']:g} bar, {d['dp_max']} beyond "
                f"dp_max {lim['dp_max']:g} bar/CAD, {d['ringing_intensity']} beyond ringing "
                f"intensity {lim['ringing_intensity']:g} MW/m^2 (each under its first reason; "
                "the engine's limits, engine.limits)"
                + (f", {d['ca50_window']} with CA50 outside {d['window'][0]:g}-"
                   f"{d['window'][1]:g} CAD aTDC" if d.get("window") else "") + ".\n")
    else:
        kept = "".join(f"Warning: {w}.\n" for w in summary.get("warnings") or [])
    return (f"# Calibration of the CA50 model\n\nData: {summary['source']}.\n{kept}"
            f"Parameter file written: `{summary['params_file']}` ({summary['written']}).\n\n"
            "Objective `soc+ca50` fits SOC (Eqn 21) and CA50 (Eqn 22) errors together; `ca50` "
            "is the CA50 RMSE alone. CA50 alone cannot separate Eqn 22's ignition-delay term from "
            "its burn term, which shows as a large SOC error.\n\n"
            "## Prediction errors (CAD; error = model - engine; max is of |error|)\n\n"
            f"{err}\n\n"
            "## Table 4: CA50 prediction error with one measurement error at a time (CAD)\n\n"
            "EGR +-5 % is read as +-5 percentage points (0.05 as a fraction); the "
            "equivalence-ratio errors are relative.\n\n"
            f"{t4_text}\n")
