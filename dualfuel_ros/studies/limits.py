"""The report's section on the engine's limits (no ROS).

What CA50 costs in peak pressure, ringing and efficiency at Table A's points, and the limit
supervisor against an infeasible reference.

- :func:`table_a_sweep`: at every distinct operating point of Table A, the warm plant at fixed
  SOIs (``engine.plant.Engine``, residual and air path converged), interpolated to CA50 targets:
  peak pressure, pressure-rise rate, ringing intensity (``engine.limits``) and gross IMEP. At a
  fixed fuelling the gross indicated efficiency is proportional to IMEP, so the IMEP lost by
  retarding is the efficiency lost.
- :func:`supervisor_runs`: ``config/cases/limits/p_max_hold.yaml`` through the loop without DDS
  (bit-identical to the graph) for every controller of the case.
- :func:`advance_runs`: ``config/cases/limits/p_max_advance.yaml``, a reference stepping earlier
  into the limit: the supervisor's predictive bound.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dualfuel_ros.cases import load_case
from dualfuel_ros.engine import limits
from dualfuel_ros.engine.plant import Demand, Engine, EngineConfig
from dualfuel_ros.resources import config_path

TABLE_A_POINTS = ((1200, 0.3, 0.25), (1200, 0.4, 0.25), (1500, 0.4, 0.25), (1200, 0.5, 0.25),
                  (1500, 0.5, 0.25), (1200, 0.3, 0.0), (1200, 0.4, 0.0), (1200, 0.4, 0.5),
                  (1500, 0.5, 0.5))
"""(speed rpm, phi_NG, EGR) of every distinct condition of Table A (phi_DI 0.4, 3.01 bar,
300 K)."""

CA50_TARGETS = (2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0)
"""CAD aTDC at which the sweep is reported."""

SOIS = tuple(float(s) for s in np.arange(-18.0, 6.01, 1.0))
"""The SOIs of the sweep, CAD aTDC."""

HOLD_CASE = ("limits", "p_max_hold.yaml")
"""The supervisor's case under config/cases/."""

ADVANCE_CASE = ("limits", "p_max_advance.yaml")
"""The predictive bound's case under config/cases/."""


def table_a_sweep(cycles: int = 8) -> list[dict]:
    """Limit quantities and IMEP against CA50 at each of :data:`TABLE_A_POINTS`.

    Returns one dict per point: ``speed``, ``phi_ng``, ``egr``, ``t_ivc`` (K, at CA50 8) and per
    quantity (``p_max``, ``dp_max``, ``ringing_intensity``, ``imep``) an array over
    :data:`CA50_TARGETS` (NaN outside the swept range).
    """
    rows = []
    for speed, phi_ng, egr in TABLE_A_POINTS:
        demand = Demand(speed=float(speed), phi_ng=phi_ng, egr=egr)
        eng = Engine(demand, EngineConfig(motored_cycles=0, initial_soi=SOIS[0]))
        got = {k: [] for k in ("ca50", "t_ivc", *limits.LIMIT_NAMES, "imep")}
        for soi in SOIS:
            for _ in range(cycles):
                _, out = eng.run_cycle(soi)
            got["ca50"].append(out.ca50)
            got["t_ivc"].append(out.t_ivc_true)
            got["imep"].append(out.imep)
            for name in limits.LIMIT_NAMES:
                got[name].append(getattr(out, name))
        ca50 = np.array(got["ca50"])
        order = np.argsort(ca50)
        row = {"speed": speed, "phi_ng": phi_ng, "egr": egr}
        for key in ("t_ivc", *limits.LIMIT_NAMES, "imep"):
            y = np.array(got[key])[order]
            row[key] = np.interp(CA50_TARGETS, ca50[order], y, left=np.nan, right=np.nan)
        row["t_ivc"] = float(row["t_ivc"][CA50_TARGETS.index(8.0)])
        rows.append(row)
    return rows


def sensitivities(rows: list[dict]) -> dict:
    """Fraction per CAD by which each limit quantity rises when CA50 advances, over the sweep.

    For each quantity, d ln x / d(-CA50) between neighbouring :data:`CA50_TARGETS` at every row
    of :func:`table_a_sweep`; returns ``{name: (smallest, largest, median)}`` (1/CAD). The
    largest values are the limit supervisor's predictive model
    (``control.limit_supervisor.SENSITIVITY``).
    """
    ca50 = np.array(CA50_TARGETS)
    out = {}
    for name in limits.LIMIT_NAMES:
        local = np.concatenate([-np.diff(np.log(r[name])) / np.diff(ca50) for r in rows])
        local = local[np.isfinite(local)]
        out[name] = (float(local.min()), float(local.max()), float(np.median(local)))
    return out


def earliest_feasible(row: dict, lim: dict) -> float:
    """Earliest CA50 target of the sweep inside every limit (NaN if none)."""
    ok = ~limits.beyond({n: row[n] for n in limits.LIMIT_NAMES}, lim)
    ok &= np.isfinite(row["p_max"])
    return float(np.array(CA50_TARGETS)[ok][0]) if ok.any() else float("nan")


def supervisor_runs() -> tuple:
    """Run the supervisor's case for each of its controllers through the loop; (case, results).

    Each result: fraction of fired cycles from 1.5 s on at or below each limit, the largest
    values, the bound and CA50 at the end of the infeasible condition, the steady-state error
    to the feasible reference over its last second, and the IMEP held against that at the
    feasible reference.
    """
    from dualfuel_ros.sim.loop import run_loop

    case = load_case(config_path("cases", *HOLD_CASE))
    t_change = case.change_times()[0]
    out = {}
    for controller in case.controllers:
        tr = run_loop(case, controller).traces
        t, fired = tr["time"], np.isfinite(tr["ca50"])
        late = fired & (t >= 1.5)
        within = {n: float(np.mean(tr[n][late] <= case.limits[n])) for n in limits.LIMIT_NAMES}
        held = fired & (t > t_change - 1.0) & (t < t_change)
        end = fired & (t > case.duration - 1.0)
        e = tr["ca50"][end] - tr["ca50_ref"][end]
        out[controller] = {
            "within": within, "p_max_max": float(np.max(tr["p_max"][late])),
            "bound": float(tr["ca50_limit"][held][-1]), "ca50_held": float(tr["ca50"][held][-1]),
            "imep_held": float(np.mean(tr["imep"][held])),
            "imep_feasible": float(np.mean(tr["imep"][end])),
            "error": (float(e.min()), float(e.max()))}
    return case, out


def advance_runs() -> tuple:
    """Run the predictive bound's case for each of its controllers through the loop.

    Returns (case, results); each result: fired cycles from the step on, how many of them go
    beyond the peak-pressure limit, the largest peak pressure after the step, and CA50, peak
    pressure and the bound in the last cycle.
    """
    from dualfuel_ros.sim.loop import run_loop

    case = load_case(config_path("cases", *ADVANCE_CASE))
    t_step = case.change_times()[0]
    out = {}
    for controller in case.controllers:
        tr = run_loop(case, controller).traces
        after = np.isfinite(tr["ca50"]) & (tr["time"] >= t_step)
        p = tr["p_max"][after]
        out[controller] = {"cycles": int(after.sum()),
                           "beyond": int(np.sum(p > case.limits["p_max"])),
                           "p_max_max": float(p.max()), "ca50_end": float(tr["ca50"][after][-1]),
                           "p_max_end": float(p[-1]),
                           "bound_end": float(tr["ca50_limit"][after][-1])}
    return case, out


def figure(rows: list[dict], path: Path) -> Path:
    """Peak pressure and ringing intensity against CA50 at Table A's points (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for row in rows:
        label = f"{row['speed']} rpm, phi_NG {row['phi_ng']}, EGR {row['egr']}"
        axes[0].plot(CA50_TARGETS, row["p_max"], marker="o", label=label)
        axes[1].plot(CA50_TARGETS, row["ringing_intensity"], marker="o", label=label)
    for ax, name, unit in ((axes[0], "p_max", "bar"), (axes[1], "ringing_intensity", "MW/m²")):
        ax.axhline(limits.DEFAULT_LIMITS[name], color="k", ls="--", lw=1)
        ax.set_xlabel("CA50, CAD aTDC")
        ax.set_ylabel(f"{name}, {unit}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6)
    fig.suptitle("Limit quantities at Table A's points (dashed: the engine's limits)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def render(rows: list[dict], hold: tuple, figure_name: str = "limits_vs_ca50.png",
           advance: tuple | None = None) -> list[str]:
    """Markdown lines of the report's limits section (``advance``: :func:`advance_runs`)."""
    lim = limits.DEFAULT_LIMITS
    lines = ["", "## The engine's limits", "",
             f"The Table 1 engine's limits (`dualfuel_ros/engine/limits.py`): peak pressure "
             f"{lim['p_max']:g} bar, pressure-rise rate {lim['dp_max']:g} bar/CAD, ringing "
             f"intensity {lim['ringing_intensity']:g} MW/m² (Eng 2002). Table A's points on the "
             "warm plant at fixed SOIs (`studies/limits.py`), interpolated to CA50; "
             "efficiency at fixed fuelling is proportional to the gross IMEP, so the last column "
             "is the efficiency lost by retarding CA50 from 8 to 12 CAD aTDC.", "",
             f"![limits](figures/{figure_name})", "",
             "| speed, φ_NG, EGR | T_IVC at CA50 8, K | p_max at CA50 4 / 8 / 12, bar | "
             "dp_max at 8, bar/CAD | RI at 4 / 8 / 12, MW/m² | earliest CA50 inside the limits "
             "| efficiency lost 8 → 12 |", "|---|---|---|---|---|---|---|"]
    i4, i8, i12 = (CA50_TARGETS.index(x) for x in (4.0, 8.0, 12.0))
    for r in rows:
        loss = 1.0 - r["imep"][i12] / r["imep"][i8]
        lines.append(
            f"| {r['speed']}, {r['phi_ng']}, {r['egr']} | {r['t_ivc']:.1f} | "
            f"{r['p_max'][i4]:.0f} / {r['p_max'][i8]:.0f} / {r['p_max'][i12]:.0f} | "
            f"{r['dp_max'][i8]:.1f} | {r['ringing_intensity'][i4]:.1f} / "
            f"{r['ringing_intensity'][i8]:.1f} / {r['ringing_intensity'][i12]:.1f} | "
            f"{earliest_feasible(r, lim):g} | {100 * loss:.1f} % |")
    case, res = hold
    lines += ["", f"### The limit supervisor against an infeasible reference "
              f"(`config/cases/{'/'.join(HOLD_CASE)}`)", "",
              f"{case.description}. Limits {case.limits} (bar, bar/CAD, MW/m²). Through the loop "
              "without DDS (bit-identical to `dualfuel run`): the share of fired cycles from "
              "1.5 s on at or below each limit, the bound (`/control/ca50_limit`) and CA50 at the "
              "end of the infeasible condition, the error to the feasible reference over the "
              "last second, and the efficiency the held phasing costs against the requested "
              "(infeasible) CA50 and against the best phasing of the sweep at this operating "
              "point (largest IMEP at fixed fuelling, on the sweep's 2-CAD grid).", "",
              "| controller | p_max ≤ limit | dp_max ≤ limit | RI ≤ limit | largest p_max, bar | "
              "bound, CAD | CA50 held, CAD | error to the feasible reference, CAD | efficiency "
              "lost by holding: vs the request / vs the best |",
              "|---|---|---|---|---|---|---|---|---|"]
    init = case.initial
    point = next((r for r in rows if (r["speed"], r["phi_ng"], r["egr"]) ==
                  (init["speed"], init["phi_ng"], init["egr"])), None)
    for name, r in res.items():
        w = r["within"]
        cost = "–"
        if point is not None:
            imep = np.interp([r["ca50_held"], float(init["ca50_ref"])], CA50_TARGETS,
                             point["imep"])
            best = int(np.nanargmax(point["imep"]))
            cost = (f"{100 * (1.0 - imep[0] / imep[1]):+.1f} % / "
                    f"{100 * (1.0 - imep[0] / point['imep'][best]):+.1f} % (best at CA50 "
                    f"{CA50_TARGETS[best]:g})")
        lines.append(
            f"| {name} | {100 * w['p_max']:.1f} % | {100 * w['dp_max']:.1f} % | "
            f"{100 * w['ringing_intensity']:.1f} % | {r['p_max_max']:.1f} | {r['bound']:.2f} | "
            f"{r['ca50_held']:.2f} | {r['error'][0]:+.3f} .. {r['error'][1]:+.3f} | {cost} |")
    if advance is not None:
        case, res = advance
        lines += ["", f"### The predictive bound: a reference stepping into the limit "
                  f"(`config/cases/{'/'.join(ADVANCE_CASE)}`)", "",
                  f"{case.description}. Before each cycle the supervisor predicts the limit "
                  "quantities at a candidate CA50 from the previous cycle's measured CA50 and "
                  "quantities (`control/limit_supervisor.py`, `SENSITIVITY`) and stops the "
                  "reference where a limit would be reached. Fired cycles from the step on:", "",
                  "| controller | cycles | beyond the p_max limit | largest p_max, bar | "
                  "last cycle: CA50, CAD / p_max, bar / bound, CAD |", "|---|---|---|---|---|"]
        for name, r in res.items():
            lines.append(f"| {name} | {r['cycles']} | {r['beyond']} | {r['p_max_max']:.1f} | "
                         f"{r['ca50_end']:.2f} / {r['p_max_end']:.1f} / {r['bound_end']:.2f} |")
    lines += ["", "Table A's cases carry no `limits` key: their references are the paper's, and "
              "the plant's `/diagnostics` counts the cycles beyond the engine's limits.", ""]
    return lines
