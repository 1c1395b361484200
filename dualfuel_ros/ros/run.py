"""Run a case's controllers through the ROS graph: ``dualfuel run CASE.yaml``.

Each controller of the case drives the graph in turn; each run leaves a bag, its metrics
(docs/metrics.md) go into ``metrics.json``, and a Fig. 7-style figure shows them all.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np

from dualfuel_ros.cases import Case, load_case, materialise
from dualfuel_ros.control import registry
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.ros.bag import read_bag
from dualfuel_ros.ros.graph import run_graph
from dualfuel_ros.sim.metrics import cylinder_metrics, run_metrics

PLANT_TOPICS = {"ca50": T.CA50, "ca50_measured": T.CA50_MEASURED, "ca50_ref": T.CA50_REF,
                "soi": T.SOI_CMD, "soi_applied": T.SOI_APPLIED,
                "speed": T.SPEED, "phi_ng": T.PHI_NG, "phi_di": T.PHI_DI, "p_ivc": T.P_IVC,
                "t_ivc": T.T_IVC, "x_r": T.X_R, "egr": T.EGR, "egr_estimate": T.EGR_ESTIMATE,
                "soc": T.SOC, "imep": T.IMEP, **T.LIMIT_TOPICS, "ca50_limit": T.CA50_LIMIT,
                **{f"analysed_{name}": topic for name, topic in T.COMBUSTION.items()},
                **T.ANALYZER_ESTIMATES}
"""Trace key -> topic of the plant's, the bench's and the analyzer's per-cycle signals."""


def trace_topics() -> dict[str, str]:
    """Return trace key -> topic of a run's traces.

    They are :data:`PLANT_TOPICS` and every registered controller's SOI and traces
    (``soi_<name>``, e.g. ``alpha``).
    """
    return {**PLANT_TOPICS, **registry.all_trace_topics()}


def memory_mb() -> dict:
    """Resident and peak resident memory of this process, MB (Linux /proc)."""
    out = {}
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(("VmRSS:", "VmHWM:")):
                out["rss_mb" if line.startswith("VmRSS") else "peak_rss_mb"] = (
                    int(line.split()[1]) / 1024.0)
    except OSError:
        pass
    return out


def traces_from_bag(bag, namespace: str = "", cylinders: int = 1) -> dict[str, np.ndarray]:
    """Per-cycle arrays (index k = cycle k) of a run's bag; ``time`` from /clock.

    ``namespace``: that of the run (``dualfuel run --namespace``), whose bag holds the names
    under ``/<namespace>``. With ``cylinders`` > 1 the per-cylinder signals are in
    ``out["cylinders"][i][key]`` (i = 1..N) and ``out["ca50_spread"]`` is max - min of the
    cylinders' CA50 in each cycle; the engine-wide ones at the top level as for one cylinder.
    """
    topics = trace_topics()
    wide = {k: t for k, t in topics.items() if cylinders == 1 or not T.is_per_cylinder(t)}
    per_cyl = {k: t for k, t in topics.items() if k not in wide}
    names = {T.resolve(T.in_cylinder(t, c, cylinders), namespace) for t in per_cyl.values()
             for c in range(1, cylinders + 1)}
    clock_topic = T.resolve(T.CLOCK, namespace)
    data = read_bag(bag, {T.resolve(t, namespace) for t in wide.values()} | names | {clock_topic})
    clock = data.get(clock_topic, [])
    out = {"time": np.array([m.clock.sec + m.clock.nanosec * 1e-9 for _, m in clock])}
    n = len(out["time"])

    def trace(topic):
        topic = T.resolve(topic, namespace)
        values = [m.data for _, m in data.get(topic, [])]
        arr = np.full(n, np.nan)
        arr[: min(n, len(values))] = values[:n]
        return arr

    for key, topic in wide.items():
        out[key] = trace(topic)
    if cylinders > 1:
        out["cylinders"] = {c: {k: trace(T.in_cylinder(t, c, cylinders))
                                for k, t in per_cyl.items()}
                            for c in range(1, cylinders + 1)}
        ca50 = np.array([cyl["ca50"] for cyl in out["cylinders"].values()])
        out["ca50_spread"] = np.ptp(ca50, axis=0)
    return out


def run_case(case: Case | str | Path, out_dir, processes=False, realtime=False, executor="events",
             progress=None, namespace: str = "", xcp: str | None = None,
             mdf4: bool = False) -> dict:
    """Run every controller of the case; write bags, metrics.json and the figure into ``out_dir``.

    With ``namespace``, the graph runs under ``/<namespace>`` (its bags hold those names).
    With ``xcp`` (``[HOST:]PORT``; port 0 picks a free one) an XCP-on-TCP slave serves the ECU
    for the whole run (every controller's graph in turn), described by ``out_dir/ecu.a2l``,
    written before the first cycle; ``results["xcp"]`` says where. With ``mdf4`` each bag is
    also exported to ``out_dir/bag/<controller>.mf4`` (:mod:`dualfuel_ros.ros.mdf`).
    """
    case = case if isinstance(case, Case) else load_case(case)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    case = materialise(case, out_dir)
    server = start_xcp(xcp, case.cylinders, out_dir / "ecu.a2l", progress) if xcp else None
    try:
        return _run_case(case, out_dir, processes, realtime, executor, progress, namespace,
                         server, mdf4)
    finally:
        if server is not None:
            server.close()


def start_xcp(address: str, cylinders: int, a2l_path: Path, progress=None):
    """Start an XCP-on-TCP slave at ``address`` (``[HOST:]PORT``); write its A2L to ``a2l_path``.

    Returns the running :class:`~dualfuel_ros.mcd.xcp.XcpTcpServer`. ValueError (one line) if the
    address is invalid or cannot be bound.
    """
    import sys

    from dualfuel_ros.mcd import a2l
    from dualfuel_ros.mcd.xcp import XcpSlave, XcpTcpServer, parse_address
    host, port = parse_address(address)
    ecu = a2l.ecu_map(cylinders)
    slave = XcpSlave(ecu, a2l_name=Path(a2l_path).stem, a2l_path=str(Path(a2l_path).resolve()))

    def log(level, text):
        print(f"dualfuel run: {text}", file=sys.stderr)

    try:
        server = XcpTcpServer(slave, host, port, log=log)
    except OSError as exc:
        raise ValueError(f"--xcp {address}: cannot listen on {host}:{port}: "
                         f"{exc.strerror or exc}") from None
    a2l.write_a2l(a2l_path, cylinders, server.host, server.port)
    log("info", f"XCP slave listening on {server.host}:{server.port} "
        f"({'TCP and UDP' if server.udp else 'TCP'}), A2L {a2l_path}")
    return server


def _run_case(case, out_dir, processes, realtime, executor, progress, namespace, server,
              mdf4) -> dict:
    results = {"case": case.name, "description": case.description, "duration": case.duration,
               "mode": (("realtime" if realtime else "lockstep")
                        + (", processes" if processes else ", one executor")),
               "namespace": f"/{namespace.strip('/')}", "runs": {}}
    if server is not None:
        results["xcp"] = {"host": server.host, "port": server.port,
                          "a2l": str(out_dir / "ecu.a2l")}
    traces = {}
    for controller in case.controllers:
        bag = out_dir / "bag" / controller
        if bag.exists():
            shutil.rmtree(bag)
        report = None
        if progress:
            def report(done, status, c=controller):
                t = status.get("message", "")
                progress(f"{case.name} {c}: cycle {done}"
                         + (f" ({t})" if t.startswith("finished") else ""))
        mem_start = memory_mb()
        run = run_graph(case, controller, bag, processes=processes, realtime=realtime,
                        executor=executor, progress=report, log_dir=out_dir / "logs",
                        namespace=namespace, xcp=server)
        mem_end = memory_mb()
        if mdf4:
            from dualfuel_ros.ros.mdf import export_mdf4
            export_mdf4(bag, bag.with_suffix(".mf4"), namespace=namespace,
                        cylinders=case.cylinders)
        tr = traces_from_bag(bag, namespace, case.cylinders)
        traces[controller] = tr
        metrics = _metrics(tr, case)
        metrics.update(bag=str(bag), wall_seconds=run.wall_seconds,
                       cycles_per_second=(run.cycles / run.wall_seconds
                                          if run.wall_seconds > 0 else None),
                       late_soi=int(run.plant_status.get("late_soi", 0) or 0),
                       plant_message=run.plant_status.get("message", ""),
                       memory_start=mem_start, memory_end=mem_end,
                       nonfinite_ca50_fired=_nonfinite(tr))
        results["runs"][controller] = metrics
    from dualfuel_ros.sim import figures as plots  # matplotlib: only once the runs are done
    if case.cylinders > 1:
        fig = plots.cylinder_figure(case, traces, out_dir / f"cylinders_{case.name}.png")
    else:
        fig = plots.case_figure(case, traces, out_dir / f"fig7_{case.name}.png")
    results["figure"] = str(fig)
    (out_dir / "metrics.json").write_text(json.dumps(results, indent=2, default=_json_default))
    return results


def _metrics(tr: dict, case: Case) -> dict:
    """Compute the run's metrics (:func:`run_metrics`).

    With N cylinders: of each cylinder (``cylinders``) and the engine-wide spreads
    (``engine``), the top-level condition list being cylinder 1's.
    """
    if case.cylinders == 1:
        fired = np.isfinite(tr["ca50"])
        return run_metrics(tr["time"], tr["ca50"], tr["ca50_ref"], tr["soi"], fired, case)
    cyls = tr["cylinders"]
    fired = np.all([np.isfinite(c["ca50"]) for c in cyls.values()], axis=0)
    per = {c: run_metrics(tr["time"], v["ca50"], tr["ca50_ref"], v["soi"], fired, case)
           for c, v in cyls.items()}
    engine = cylinder_metrics(tr["time"], np.array([v["ca50"] for v in cyls.values()]),
                              np.array([v["imep"] for v in cyls.values()]), tr["ca50_ref"],
                              fired, case)
    out = dict(per[1])
    out.update(cylinders=per, engine=engine, fired_cycles=int(fired.sum()),
               soi_min=min(m["soi_min"] for m in per.values()),
               soi_max=max(m["soi_max"] for m in per.values()))
    return out


def _nonfinite(tr: dict) -> int:
    """Count fired cycles (after the 2 motored ones) without a CA50, over every cylinder."""
    rows = [c["ca50"] for c in tr["cylinders"].values()] if "cylinders" in tr else [tr["ca50"]]
    return int(sum(np.sum(~np.isfinite(r[2:])) for r in rows))


def _json_default(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(type(x))


def summary_lines(results: dict) -> list[str]:
    """Summarise the results of :func:`run_case` as lines for the terminal.

    Parameters
    ----------
    results : dict
        What :func:`run_case` returned (or its ``metrics.json``).

    Returns
    -------
    list of str
        A header line, per controller its speed and late SOIs followed by one line per
        condition (a single summary line when there are more than six, an N-cylinder summary
        with :func:`cylinder_summary`), and the files written.
    """
    lines = [f"{results['case']}: {results['description']} ({results['mode']})"]
    for controller, m in results["runs"].items():
        lines.append(f"  {controller}: {m['cycles']} cycles in {m['wall_seconds']:.1f} s "
                     f"({m['cycles_per_second']:.0f} cycles/s), late SOI {m['late_soi']}")
        if "engine" in m:
            lines += cylinder_summary(m)
            continue
        conds = m["conditions"]
        if len(conds) > 6:
            sses = [c["steady_state_error"] for c in conds if c.get("steady_state_error")]
            settled = sum(c["settling_cycles"] is not None for c in conds)
            lines.append(f"    {len(conds)} conditions: steady-state error "
                         f"{min(x['min'] for x in sses):+.3f} .. "
                         f"{max(x['max'] for x in sses):+.3f} CAD, {settled} settled; SOI "
                         f"{m['soi_min']:+.1f} .. {m['soi_max']:+.1f} CAD; CA50 error SD "
                         f"{m['error_sd']:.3f}, "
                         f"max {m['error_max']:.3f} CAD; {m['nonfinite_ca50_fired']} fired cycles "
                         f"without CA50; "
                         f"RSS {m['memory_start'].get('rss_mb', 0):.0f} -> "
                         f"{m['memory_end'].get('rss_mb', 0):.0f} MB")
            conds = []
        for i, c in enumerate(conds):
            sse = c.get("steady_state_error")
            if not sse:
                lines.append(f"    condition {i + 1}: no steady-state window")
                continue
            settle = c["settling_cycles"]
            lines.append(
                f"    condition {i + 1}: steady-state error {sse['min']:+.3f} .. "
                f"{sse['max']:+.3f} CAD (mean {sse['mean']:+.3f}), "
                f"{f'settled in {settle} cycles' if settle is not None else 'not settled'}, "
                f"overshoot {c['overshoot']:.3f} CAD, "
                f"CA50 {c['transient_min']:.2f} .. {c['transient_max']:.2f} during the transient")
    lines.append(f"  wrote {results['figure']} and metrics.json")
    return lines


def cylinder_summary(m: dict) -> list[str]:
    """Summarise an N-cylinder run, one line per condition.

    The spreads, the worst cylinder's steady-state error and the cycles to balance.
    """
    lines = []
    for i, c in enumerate(m["engine"]["conditions"]):
        if c["ca50_spread"] is None:
            lines.append(f"    condition {i + 1}: no steady-state window")
            continue
        errs = [cm["conditions"][i]["steady_state_error"] for cm in m["cylinders"].values()]
        lo = min(e["min"] for e in errs if e)
        hi = max(e["max"] for e in errs if e)
        bal = c["balanced_cycles"]
        lines.append(f"    condition {i + 1}: CA50 spread {c['ca50_spread']:.3f} CAD, IMEP spread "
                     f"{c['imep_spread_pct']:.1f} %, steady-state error of the cylinders "
                     f"{lo:+.3f} .. {hi:+.3f} CAD, "
                     + (f"balanced (all within ±0.1 CAD, spread ≤ 0.2 CAD) after {bal} cycles"
                        if bal is not None else "not balanced"))
    return lines
