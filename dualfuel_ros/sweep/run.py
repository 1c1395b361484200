"""``dualfuel sweep SWEEP.yaml``: every scenario of a sweep file in closed loop, on Dask.

Each scenario (a base case with its drawn perturbations) runs every controller of the sweep in
the loop without DDS (``sim/loop.py``, the graph's code bit for bit) on a Dask
distributed cluster: an embedded ``LocalCluster`` (``--workers N``, default one worker process
per core) or an existing scheduler (``--scheduler tcp://host:8786``); both go through
:func:`run_sweep` and the same task function, :func:`run_scenario`.

Results in ``DIR``:

- ``parts/<scenario>.json``: the rows of one finished scenario, written atomically by this
  process as soon as the scenario's result arrives; a rerun of the same command skips every
  scenario that has its part (after Ctrl-C, a killed worker or a killed sweep), so no finished
  row is lost or recomputed;
- ``results.parquet``, ``results.csv``: one row per scenario x controller x operating condition
  (inputs, perturbations, metrics of ``sim/metrics.py``);
- ``summary.md``: percentiles of each metric per controller and variant;
- ``figures/``: distributions per variant and controller, errors against each perturbation;
- ``sweep.json``: the sweep's fingerprint, counts and timing.
"""

from __future__ import annotations

import json
import math
import os
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from dualfuel_ros.cases import SIGNALS
from dualfuel_ros.model.coefficients import PARAMETER_NAMES, ModelCoefficients
from dualfuel_ros.sim.loop import SignalError, case_coefficients, run_controllers, run_loop
from dualfuel_ros.sim.metrics import run_metrics
from dualfuel_ros.sweep.files import Scenario, Sweep, SweepError, scenario_case, scenarios

METRICS = ("steady_state_error", "abs_steady_state_error", "settling_cycles", "overshoot",
           "error_sd", "max_abs_error")
"""Metric columns of a row (CAD, cycles); summary.md gives their percentiles."""

PERCENTILES = (5, 25, 50, 75, 95)


def loop_errors(scenario: Scenario, case=None, controller: str = ""
                ) -> tuple[dict, dict | None]:
    """(signal errors, controller models or None) the loop adds to the case.

    A model error perturbs each controller's own coefficient set (the case's ``calibration``
    for it): the models are given per controller of ``controller``'s run of ``case``.
    """
    signals, model = {}, {}
    for key, v in scenario.values.items():
        part = key.split(".")
        if part[0] == "signals":
            setattr(signals.setdefault(part[1], SignalError()), part[2], v)
        elif part[0] == "model":
            model.setdefault(part[1], {})[part[2]] = v
    if not model:
        return signals, None
    case = case or scenario_case(scenario)
    names = run_controllers(case, controller or case.controllers[0])
    out = {}
    for ctrl, base in case_coefficients(case, names).items():
        d = {n: getattr(base, n) for n in PARAMETER_NAMES}
        for name, err in model.items():
            d[name] = d[name] * (1.0 + err.get("scale", 0.0)) + err.get("bias", 0.0)
        out[ctrl] = ModelCoefficients(**d)
    return signals, out


def _num(x):
    return math.nan if x is None else float(x)


def run_scenario(scenario: Scenario) -> list[dict]:
    """Run one scenario (on a worker): a row per controller, cylinder and operating condition.

    A scenario the loop refuses (e.g. a model error that makes Eqn 22 meaningless) gives one
    row per controller with ``error`` set, instead of stopping the sweep.
    """
    t0 = time.perf_counter()
    head = {"scenario": scenario.id, "variant": scenario.variant, "case": scenario.base,
            "draw": scenario.draw, "seed": int(scenario.case_doc.get("seed", 0))}
    pert = {f"pert.{k}": float(v) for k, v in scenario.values.items()}
    rows = []
    for controller in scenario.controllers:
        try:
            case = scenario_case(scenario)
            signal_errors, coeffs = loop_errors(scenario, case, controller)
            run = run_loop(case, controller, coeffs, signal_errors)
        except ValueError as exc:
            rows.append({**head, "controller": controller, "cylinder": 0, "condition": -1,
                         **pert, "error": str(exc)})
            continue
        tr = run.traces
        if case.cylinders == 1:
            per, fired = {1: tr}, np.isfinite(tr["ca50"])
        else:  # as dualfuel run: a cycle counts as fired when every cylinder has a CA50
            per = tr["cylinders"]
            fired = np.all([np.isfinite(v["ca50"]) for v in per.values()], axis=0)
        for cyl, tc in per.items():
            m = run_metrics(tr["time"], tc["ca50"], tr["ca50_ref"], tc["soi"], fired, case)
            rows += _rows(m, case, {**head, "controller": controller, "cylinder": cyl}, pert,
                          run.warnings)
    wall = time.perf_counter() - t0
    for r in rows:
        r["scenario_wall_s"] = wall
    return rows


def _rows(m: dict, case, head: dict, pert: dict, warnings: int) -> list[dict]:
    """One row per operating condition of one run's (one cylinder's) metrics ``m``."""
    rows = []
    for ci, c in enumerate(m["conditions"]):
        sse = c.get("steady_state_error") or {}
        t_end = c.get("end_time", case.duration)
        rows.append({
            **head, "condition": ci,
            "start_time": _num(c.get("start_time")), "end_time": _num(t_end),
            **{f"in.{s}": float(case.value(s, t_end)) for s in SIGNALS}, **pert,
            "steady_state_error": _num(sse.get("mean")),
            "abs_steady_state_error": abs(_num(sse.get("mean"))),
            "steady_state_error_min": _num(sse.get("min")),
            "steady_state_error_max": _num(sse.get("max")),
            "settling_cycles": _num(c.get("settling_cycles")),
            "settled": c.get("settling_cycles") is not None,
            "overshoot": _num(c.get("overshoot")), "error_sd": _num(c.get("error_sd")),
            "max_abs_error": _num(c.get("max_abs_error")), "cycles": int(c["cycles"]),
            "run_error_sd": _num(m["error_sd"]), "soi_min": _num(m["soi_min"]),
            "soi_max": _num(m["soi_max"]), "warnings": warnings, "error": ""})
    return rows


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None):
    """Connect a Dask distributed client, to a cluster of our own or to ``scheduler``.

    Without ``scheduler``: an embedded LocalCluster of ``workers`` processes (one thread each;
    default one per core).
    """
    import logging

    from distributed import Client, LocalCluster
    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR,
                           preload=["dualfuel_ros.sweep.dask_worker_setup"])
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def prepare_out(sweep: Sweep, out: Path) -> Path:
    """Create ``out/parts``; refuse a folder that holds another sweep's parts."""
    parts = out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    meta = out / "sweep.json"
    fp = sweep.fingerprint()
    if meta.exists():
        try:
            old = json.loads(meta.read_text()).get("fingerprint")
        except (OSError, ValueError):
            old = None
        if old != fp and any(parts.glob("*.json")):
            raise SweepError(f"{out}: holds results of a different sweep (fingerprint {old}, this "
                             f"one {fp}); use another --out or delete the folder")
    for tmp in parts.glob(".*.tmp"):
        tmp.unlink()
    return parts


def run_sweep(sweep: Sweep, out, workers: int | None = None, scheduler: str | None = None,
              progress=None) -> dict:
    """Run the scenarios that have no part file yet, then merge all parts into the results.

    Returns a summary: counts (total, already done, run now), wall time, throughput and the
    paths written.
    """
    from distributed import as_completed
    out = Path(out)
    parts = prepare_out(sweep, out)
    everything = list(scenarios(sweep))
    todo = [s for s in everything if not (parts / f"{s.id}.json").exists()]
    skipped = len(everything) - len(todo)
    info = {"name": sweep.name, "fingerprint": sweep.fingerprint(), "file": sweep.path,
            "scenarios": len(everything), "controllers": list(sweep.controllers)}
    _write_atomic(out / "sweep.json", json.dumps(info, indent=2))
    say = progress.say if progress else (lambda text: None)
    say(f"{sweep.name}: {len(everything)} scenarios x {len(sweep.controllers)} controllers; "
        f"{skipped} already done in {parts}, {len(todo)} to run")
    t0 = time.perf_counter()
    cluster_workers = 0
    if todo:
        with dask_client(workers, scheduler) as client:
            cluster_workers = len(client.scheduler_info(n_workers=-1)["workers"])
            say(f"cluster: {scheduler or 'embedded LocalCluster'}, {cluster_workers} workers")
            fp = sweep.fingerprint()
            futures = client.map(run_scenario, todo, key=[f"scenario-{fp}-{s.id}" for s in todo],
                                 retries=2)
            done = 0
            for fut in as_completed(futures):
                rows = fut.result()
                _write_atomic(parts / f"{rows[0]['scenario']}.json", json.dumps(rows))
                fut.release()
                done += 1
                if progress:
                    progress.bar("scenarios", done, len(todo), time.perf_counter() - t0)
    wall = time.perf_counter() - t0
    rows = merge_parts(parts, [s.id for s in everything])
    for r in rows:  # a variant without a perturbation has it at zero
        for k in sweep.perturbation_keys():
            r.setdefault(f"pert.{k}", 0.0)
    paths = write_results(rows, out, sweep)
    info.update(ran=len(todo), already_done=skipped, wall_s=wall, workers=cluster_workers,
                scenarios_per_s=len(todo) / wall if todo and wall > 0 else None,
                rows=len(rows), errors=sum(1 for r in rows if r.get("error")), **paths)
    _write_atomic(out / "sweep.json", json.dumps(info, indent=2))
    return info


def merge_parts(parts: Path, ids: list[str]) -> list[dict]:
    """All rows of the scenarios ``ids``, in sweep order; SweepError if one is missing."""
    rows = []
    for sid in ids:
        path = parts / f"{sid}.json"
        try:
            rows.extend(json.loads(path.read_text()))
        except (OSError, ValueError) as exc:
            raise SweepError(f"{path}: scenario result missing or unreadable ({exc}); rerun "
                             "the same command to compute it") from None
    return rows


def _columns(rows: list[dict]) -> list[str]:
    cols = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return cols


def write_results(rows: list[dict], out: Path, sweep: Sweep) -> dict:
    """results.parquet, results.csv, summary.md and the figures from the merged rows."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq
    cols = _columns(rows)
    data = {}
    for c in cols:
        values = [r.get(c) for r in rows]
        if all(isinstance(v, str) or v is None for v in values):
            data[c] = pa.array(["" if v is None else v for v in values], pa.string())
        elif all(isinstance(v, bool) or v is None for v in values):
            data[c] = pa.array(values, pa.bool_())
        elif any(isinstance(v, float) for v in values):
            data[c] = pa.array([math.nan if v is None else float(v) for v in values],
                               pa.float64())
        else:
            data[c] = pa.array(values, pa.int64())
    table = pa.table(data)
    pq.write_table(table, out / "results.parquet")
    pacsv.write_csv(table, out / "results.csv")
    summary = out / "summary.md"
    summary.write_text(summary_markdown(rows, sweep))
    from dualfuel_ros.sweep import figures as sweep_plots
    figures = sweep_plots.figures(rows, sweep, out / "figures")
    return {"parquet": str(out / "results.parquet"), "csv": str(out / "results.csv"),
            "summary": str(summary), "figures": [str(f) for f in figures]}


def _percentile_row(values) -> list[str]:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return ["-"] * (len(PERCENTILES) + 1)
    return [f"{p:.3f}" for p in np.percentile(v, PERCENTILES)] + [f"{v.max():.3f}"]


def summary_markdown(rows: list[dict], sweep: Sweep) -> str:
    """summary.md: per metric, its percentiles per controller and variant."""
    ok = [r for r in rows if not r.get("error")]
    errors = len(rows) - len(ok)
    lines = [f"# Sweep {sweep.name}", "", sweep.description, "",
             f"{sweep.scenario_count()} scenarios ({len(sweep.cases)} base cases x "
             f"{len(sweep.variants)} variants, {sweep.scenarios} draw(s) each unless the variant "
             "says otherwise), controllers "
             f"{', '.join(sweep.controllers)}: {len(ok)} rows (scenario x controller x operating "
             f"condition){f', {errors} refused runs' if errors else ''}. Error e = CA50 - "
             "reference, CAD; steady-state error: mean of e over the last second of a condition; "
             "settling: cycles until e stays within 0.1 CAD of it (unsettled conditions are left "
             "out of that table and counted); CA50 error SD over the condition.", ""]
    groups = sorted({(r["variant"], r["controller"]) for r in ok},
                    key=lambda g: ([v.name for v in sweep.variants].index(g[0]), g[1]))
    head = "| variant | controller | n | " + " | ".join(f"p{p}" for p in PERCENTILES) + " | max |"
    rule = "|---|---|---|" + "---|" * (len(PERCENTILES) + 1)
    for metric in METRICS:
        lines += [f"## {metric}", "", head, rule]
        for variant, ctrl in groups:
            sel = [r for r in ok if r["variant"] == variant and r["controller"] == ctrl]
            values = [r[metric] for r in sel]
            n = sum(1 for v in values if math.isfinite(v))
            extra = ""
            if metric == "settling_cycles":
                extra = f" ({len(sel) - n} unsettled)"
            cells = " | ".join(_percentile_row(values))
            lines.append(f"| {variant} | {ctrl} | {n}{extra} | {cells} |")
        lines.append("")
    return "\n".join(lines)
