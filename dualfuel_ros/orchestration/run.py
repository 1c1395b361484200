"""``dualfuel run CASE.yaml``: each of the case's controllers through the ROS graph, a bag per
run, metrics (docs/metrics.md) and a Fig. 7-style figure."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np

from dualfuel_ros.orchestration import plots
from dualfuel_ros.cases import Case, load_case, materialise
from dualfuel_ros.orchestration.graph import run_graph
from dualfuel_ros.orchestration.metrics import run_metrics
from dualfuel_ros.orchestration.recording import read_bag
from dualfuel_ros.nodes import topics as T

TRACE_TOPICS = {"ca50": T.CA50, "ca50_measured": T.CA50_MEASURED, "ca50_ref": T.CA50_REF,
                "soi": T.SOI_CMD, "soi_applied": T.SOI_APPLIED, "soi_adaptive": T.ADAPTIVE_SOI, "soi_feedforward": T.FEEDFORWARD_SOI,
                "speed": T.SPEED, "phi_ng": T.PHI_NG, "phi_di": T.PHI_DI, "p_ivc": T.P_IVC,
                "t_ivc": T.T_IVC, "x_r": T.X_R, "egr": T.EGR, "egr_estimate": T.EGR_ESTIMATE,
                "soc": T.SOC, "imep": T.IMEP, "alpha": T.ADAPTIVE_ALPHA, "beta": T.ADAPTIVE_BETA}


def memory_mb() -> dict:
    """Resident and peak resident memory of this process, MB (Linux /proc)."""
    out = {}
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(("VmRSS:", "VmHWM:")):
                out["rss_mb" if line.startswith("VmRSS") else "peak_rss_mb"] = int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return out


def traces_from_bag(bag, namespace: str = "") -> dict[str, np.ndarray]:
    """Per-cycle arrays (index k = cycle k) of a run's bag; ``time`` from /clock.

    ``namespace``: that of the run (``dualfuel run --namespace``), whose bag holds the names
    under ``/<namespace>``."""
    names = {key: T.resolve(topic, namespace) for key, topic in TRACE_TOPICS.items()}
    clock_topic = T.resolve(T.CLOCK, namespace)
    data = read_bag(bag, set(names.values()) | {clock_topic})
    clock = data.get(clock_topic, [])
    out = {"time": np.array([m.clock.sec + m.clock.nanosec * 1e-9 for _, m in clock])}
    n = len(out["time"])
    for key, topic in names.items():
        values = [m.data for _, m in data.get(topic, [])]
        arr = np.full(n, np.nan)
        arr[: min(n, len(values))] = values[:n]
        out[key] = arr
    return out


def run_case(case: Case | str | Path, out_dir, processes=False, realtime=False, executor="events",
             progress=None, namespace: str = "") -> dict:
    """Run every controller of the case; write bags, metrics.json and the figure into ``out_dir``.

    With ``namespace``, the graph runs under ``/<namespace>`` (its bags hold those names)."""
    case = case if isinstance(case, Case) else load_case(case)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    case = materialise(case, out_dir)
    results = {"case": case.name, "description": case.description, "duration": case.duration,
               "mode": ("realtime" if realtime else "lockstep") + (", processes" if processes else ", one executor"),
               "namespace": f"/{namespace.strip('/')}", "runs": {}}
    traces = {}
    for controller in case.controllers:
        bag = out_dir / "bag" / controller
        if bag.exists():
            shutil.rmtree(bag)
        report = None
        if progress:
            def report(done, status, c=controller):
                t = status.get("message", "")
                progress(f"{case.name} {c}: cycle {done}" + (f" ({t})" if t.startswith("finished") else ""))
        mem_start = memory_mb()
        run = run_graph(case, controller, bag, processes=processes, realtime=realtime, executor=executor,
                        progress=report, log_dir=out_dir / "logs", namespace=namespace)
        mem_end = memory_mb()
        tr = traces_from_bag(bag, namespace)
        traces[controller] = tr
        fired = np.isfinite(tr["ca50"])
        metrics = run_metrics(tr["time"], tr["ca50"], tr["ca50_ref"], tr["soi"], fired, case)
        metrics.update(bag=str(bag), wall_seconds=run.wall_seconds,
                       cycles_per_second=run.cycles / run.wall_seconds if run.wall_seconds > 0 else None,
                       late_soi=int(run.plant_status.get("late_soi", 0) or 0),
                       plant_message=run.plant_status.get("message", ""),
                       memory_start=mem_start, memory_end=mem_end,
                       nonfinite_ca50_fired=int(np.sum(~np.isfinite(tr["ca50"][2:]))))
        results["runs"][controller] = metrics
    fig = plots.case_figure(case, traces, out_dir / f"fig7_{case.name}.png")
    results["figure"] = str(fig)
    (out_dir / "metrics.json").write_text(json.dumps(results, indent=2, default=_json_default))
    return results


def _json_default(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(type(x))


def summary_lines(results: dict) -> list[str]:
    lines = [f"{results['case']}: {results['description']} ({results['mode']})"]
    for controller, m in results["runs"].items():
        lines.append(f"  {controller}: {m['cycles']} cycles in {m['wall_seconds']:.1f} s "
                     f"({m['cycles_per_second']:.0f} cycles/s), late SOI {m['late_soi']}")
        conds = m["conditions"]
        if len(conds) > 6:
            sses = [c["steady_state_error"] for c in conds if c.get("steady_state_error")]
            settled = sum(c["settling_cycles"] is not None for c in conds)
            lines.append(f"    {len(conds)} conditions: steady-state error {min(x['min'] for x in sses):+.3f} .. "
                         f"{max(x['max'] for x in sses):+.3f} CAD, {settled} settled; SOI "
                         f"{m['soi_min']:+.1f} .. {m['soi_max']:+.1f} CAD; CA50 error SD {m['error_sd']:.3f}, "
                         f"max {m['error_max']:.3f} CAD; {m['nonfinite_ca50_fired']} fired cycles without CA50; "
                         f"RSS {m['memory_start'].get('rss_mb', 0):.0f} -> {m['memory_end'].get('rss_mb', 0):.0f} MB")
            conds = []
        for i, c in enumerate(conds):
            sse = c.get("steady_state_error")
            if not sse:
                lines.append(f"    condition {i + 1}: no steady-state window")
                continue
            settle = c["settling_cycles"]
            lines.append(f"    condition {i + 1}: steady-state error {sse['min']:+.3f} .. {sse['max']:+.3f} "
                         f"CAD (mean {sse['mean']:+.3f}), "
                         f"{f'settled in {settle} cycles' if settle is not None else 'not settled'}, overshoot {c['overshoot']:.3f} CAD, "
                         f"CA50 {c['transient_min']:.2f} .. {c['transient_max']:.2f} during the transient")
    lines.append(f"  wrote {results['figure']} and metrics.json")
    return lines
