"""The ``dualfuel`` command: ``dualfuel <subcommand> --help`` for each job.

Errors the user can fix (a bad case file, a bad argument) end with one line on stderr and exit
status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from dualfuel_ros import interrupts

try:
    from rclpy.executors import ExternalShutdownException
except ImportError:  # the pure layers work without ROS
    class ExternalShutdownException(Exception):
        """Stand-in for rclpy's exception when ROS is not installed: never raised."""


class UserError(Exception):
    """A problem with the user's input; printed as one line, exit status 2."""


def _cmd_calibrate(args) -> int:
    from dualfuel_ros.ros.progress import Progress
    from dualfuel_ros.studies import calibration as calibrate
    progress = Progress("calibrate")
    summary = calibrate.run(args.out, data_csv=args.data, n_points=args.points, seed=args.seed,
                            holdout=args.holdout, params_out=args.params_out, method=args.method,
                            objective=args.objective, max_iter=args.max_iter, progress=progress,
                            box=args.box, engine=args.engine)
    print(calibrate.render_markdown(summary))
    print(f"wrote {summary['params_file']}, {summary['csv']}, "
          f"{', '.join(summary['figures'].values())} and {args.out}/calibration.md "
          f"in {progress.elapsed():.1f} s")
    return 0


def _cmd_run(args) -> int:
    from dualfuel_ros.cases import CaseError, load_case
    from dualfuel_ros.ros.graph import RunError
    from dualfuel_ros.ros.progress import Progress
    from dualfuel_ros.ros.run import run_case, summary_lines
    progress = Progress("run")
    out = args.out or f"out/{Path(args.case).stem}"
    live = contextlib.nullcontext()
    if args.live is not None:
        from dualfuel_ros.ros.live import LiveProcess
        live = LiveProcess(args.live, args.live_host, args.namespace,
                           Path(out) / "logs" / "live.log")
    try:
        case = load_case(args.case)  # a bad case file is refused before a server starts
        with live:
            if args.live is not None:
                print(f"dualfuel run: Foxglove server at {live.url} (log: {live.log_path})",
                      flush=True)
            results = run_case(case, out, processes=args.processes, realtime=args.realtime,
                               executor=args.executor,
                               progress=lambda text: progress.step_text(text),
                               namespace=args.namespace, xcp=args.xcp, mdf4=args.mdf4)
    except (CaseError, RunError) as exc:
        raise UserError(str(exc)) from None
    except RuntimeError as exc:
        if args.live is None or "Foxglove server" not in str(exc):
            raise
        raise UserError(str(exc)) from None
    print("\n".join(summary_lines(results)))
    return 0


def _cmd_a2l(args) -> int:
    from dualfuel_ros.mcd import a2l
    from dualfuel_ros.mcd.xcp import parse_address
    cylinders = args.cylinders
    if args.case:
        from dualfuel_ros.cases import CaseError, load_case
        from dualfuel_ros.nodes.test_bench import resolve_case
        try:
            cylinders = load_case(resolve_case(args.case)).cylinders
        except CaseError as exc:
            raise UserError(str(exc)) from None
    host, port = parse_address(args.xcp)
    text = a2l.a2l_text(a2l.ecu_map(cylinders), host, port,
                        name=Path(args.out).stem if args.out else "ecu")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text)
        print(f"wrote {args.out} ({cylinders} cylinder(s), XCP on TCP {host}:{port})")
    else:
        sys.stdout.write(text)
    return 0


def _cmd_export(args) -> int:
    from dualfuel_ros.ros.mdf import ExportError, export_csv, export_mdf4
    if not args.mdf4 and not args.csv:
        raise UserError("name an output: --mdf4 OUT.mf4 and/or --csv OUT.csv")
    try:
        for fmt, out, fn in (("MDF4", args.mdf4, export_mdf4), ("CSV", args.csv, export_csv)):
            if out:
                info = fn(args.bag, out, namespace=args.namespace, cylinders=args.cylinders)
                print(f"wrote {out} ({fmt}: {info['channels']} channels, {info['cycles']} "
                      f"cycles, {info['traces']} pressure traces)")
    except ExportError as exc:
        raise UserError(str(exc)) from None
    return 0


def _cmd_report(args) -> int:
    from dualfuel_ros.ros.progress import Progress
    from dualfuel_ros.studies import report
    progress = Progress("report")
    path = report.run(args.out, quick=args.quick, progress=progress)
    print(f"wrote {path} and its figures in {progress.elapsed():.0f} s")
    return 0


def _cmd_bench(args) -> int:
    from dualfuel_ros.bench import benchmark
    from dualfuel_ros.ros.progress import Progress
    progress = Progress("bench")
    if args.only == "plant":
        results = benchmark.run_plant(args.out, quick=args.quick, progress=progress)
        print(benchmark.plant_table(results))
        print(f"saved {args.out} ({progress.elapsed():.0f} s)")
        return 0
    if args.only == "analyzer":
        results = benchmark.run_analyzer(args.out, quick=args.quick, progress=progress)
        print(benchmark.analyzer_table(results))
        print(f"saved {args.out} ({progress.elapsed():.0f} s)")
        return 0
    if args.only == "live":
        results = benchmark.run_live(args.out, args.realtime_cycles or (250 if args.quick
                                                                        else 500),
                                     progress=progress,
                                     rounds=1 if args.quick else benchmark.LIVE_ROUNDS)
        print(benchmark.live_table(results))
        print(f"saved {args.out} ({progress.elapsed():.0f} s)")
        return 0
    results = benchmark.run(args.out, quick=args.quick, realtime_cycles=args.realtime_cycles,
                            progress=progress)
    print(benchmark.table(results))
    print(f"saved {args.out} ({progress.elapsed():.0f} s)")
    return 0


def _cmd_sweep(args) -> int:
    from dualfuel_ros.ros.progress import Progress
    from dualfuel_ros.sweep.files import SweepError, load_sweep
    from dualfuel_ros.sweep.run import run_sweep
    progress = Progress("sweep")
    try:
        sweep = load_sweep(args.sweep)
        out = Path(args.out or f"out/sweeps/{sweep.name}")
        info = run_sweep(sweep, out, workers=args.workers, scheduler=args.scheduler,
                         progress=progress)
    except SweepError as exc:
        raise UserError(str(exc)) from None
    except KeyboardInterrupt:
        print(f"dualfuel sweep: interrupted; finished scenarios are kept in {out}/parts; run the "
              "same command again to finish the sweep", file=sys.stderr)
        return 130
    rate = f", {info['scenarios_per_s']:.2f} scenarios/s on {info['workers']} workers" \
        if info["scenarios_per_s"] else ""
    print(f"{info['scenarios']} scenarios ({info['already_done']} already done, {info['ran']} run "
          f"in {info['wall_s']:.1f} s{rate}), {info['rows']} rows"
          + (f", {info['errors']} refused runs" if info["errors"] else ""))
    print(f"wrote {info['parquet']}, {info['csv']}, {info['summary']} and "
          f"{len(info['figures'])} figures in {out / 'figures'}")
    return 0


def _cmd_echo(args) -> int:
    from dualfuel_ros.ros.echo import echo
    return echo(args.topic, count=1 if args.once else args.n, wait=args.wait,
                namespace=args.namespace)


def _cmd_live(args) -> int:
    from dualfuel_ros.ros.live import serve
    return serve(args.namespace, port=args.port, host=args.host, duration=args.duration,
                 nice=args.nice, forward=args.forward, source=args.source)


def _cmd_record(args) -> int:
    from dualfuel_ros.ros.record import record
    if not args.all and not args.topics:
        raise UserError("name the topics to record, or --all")
    return record(args.output, None if args.all else args.topics, duration=args.duration,
                  namespace=args.namespace)


def _niceness(text: str) -> int | str:
    if text == "idle":
        return text
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 19:
        raise argparse.ArgumentTypeError(f"{text!r}: a niceness 0-19 or idle")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{value} must be positive")
    return value


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{value} is not a port number (0..65535; 0: any free "
                                         "port)")
    return value


def _namespace(text: str) -> str:
    """Check a ROS namespace given on the command line and drop its leading slash.

    ``"rig2"``, ``"/rig2"`` and ``"a/b"`` are accepted; argparse reports anything else.
    """
    ns = text.strip("/")
    if ns and not all(part and (part[0].isalpha() or part[0] == "_")
                      and all(c.isalnum() or c == "_" for c in part) for part in ns.split("/")):
        raise argparse.ArgumentTypeError(f"{text!r} is not a ROS namespace (letters, digits, _ "
                                         "and /, each part starting with a letter or _)")
    return ns


def calibrate_boxes():
    """Names of the calibrations ``dualfuel calibrate --box`` can regenerate."""
    from dualfuel_ros.studies.calibration import CALIBRATIONS
    return CALIBRATIONS


BOX_METAVAR = "{table2,operating}"
"""How ``--box`` shows its choices: the names of :func:`calibrate_boxes` (test_docs checks it),
written out so that building the parser does not import the calibration study (scipy and the
plant: about 2.5 s CPU for every ``dualfuel`` command)."""


class _LazyChoices:
    """Choices argparse reads only to check a given value or to list them in an error."""

    def __init__(self, names):
        self.names = names

    def __iter__(self):
        return iter(self.names())

    def __contains__(self, value):
        return value in self.names()


def build_parser() -> argparse.ArgumentParser:
    """Build the ``dualfuel`` argument parser, one subcommand per job.

    Returns
    -------
    argparse.ArgumentParser
        Parser whose parsed arguments carry ``func``, the subcommand's handler.
    """
    parser = argparse.ArgumentParser(prog="dualfuel", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("calibrate",
                       help="fit the CA50 model (Eqn 22) to the virtual engine or to a CSV",
                       description="Generate (or read) steady-state data, fit Eqn 22 by gradient "
                       "descent and Levenberg-Marquardt, write the ROS parameter file, the parity "
                       "plots (Fig. 4) and the measurement-error study (Table 4).")
    p.add_argument("--data", metavar="CSV", help="your own data (columns: see README); default: "
                   "generate from the virtual engine")
    p.add_argument("--box", choices=_LazyChoices(calibrate_boxes), metavar=BOX_METAVAR,
                   default="table2",
                   help="ranges of the generated data set and the shipped file written: table2 = "
                   "the paper's Table 2 with the SOIs that phase our engine at CA50 2-14 CAD "
                   "(config/params/model_calibrated.yaml, the paper's Fig. 4), "
                   "operating = the range the engine reaches in the cases "
                   "(config/params/model_operating.yaml, the nodes' default)")
    p.add_argument("--points", type=_positive_int, default=1054,
                   help="points to generate (default 1054)")
    p.add_argument("--seed", type=int, default=0, help="seed of the data set and hold-out split")
    p.add_argument("--engine", default="table1", metavar="NAME|PATH",
                   help="engine file (a name in config/engines/ or a path) the plant runs and "
                        "the model is fitted with (default: table1)")
    p.add_argument("--holdout", type=float, default=0.2,
                   help="share of points held out (default 0.2)")
    p.add_argument("--out", default="out/calibration",
                   help="output folder (default out/calibration)")
    p.add_argument("--params-out", metavar="YAML", default=None,
                   help="parameter file to write (default: the --box's shipped file)")
    p.add_argument("--method", choices=["gradient-descent", "levenberg-marquardt"],
                   default=None, help="fit written to the parameter file (default: the --box's: "
                   "table2 gradient-descent, operating levenberg-marquardt)")
    p.add_argument("--objective", choices=["soc+ca50", "ca50"], default=None,
                   help="fit objective of the written fit (default: the --box's: ca50 for both)")
    p.add_argument("--max-iter", type=_positive_int, default=20000,
                   help="gradient-descent iterations")
    p.set_defaults(func=_cmd_calibrate)

    p = sub.add_parser("run",
                       help="run a case file through the ROS graph, record a bag, compute metrics",
                       description="Run each controller the case lists (a fresh plant each), "
                       "record every topic to DIR/bag/<controller>/ (rosbag2, MCAP), write "
                       "DIR/metrics.json and DIR/fig7_<case>.png.")
    p.add_argument("case", help="case file (YAML), e.g. config/cases/case1.yaml")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output folder (default out/<case name>)")
    p.add_argument("--processes", action="store_true", help="run every node in its own process")
    p.add_argument("--realtime", action="store_true", help="pace the plant by the wall clock")
    p.add_argument("--executor", choices=["events", "single"], default="events",
                   help="executor of the in-process graph (default: rclpy's EventsExecutor)")
    p.add_argument("--namespace", metavar="NS", default="", type=_namespace,
                   help="run the whole graph under /NS (its topics /NS/engine/..., its clock "
                   "/NS/clock), e.g. to run two graphs in one ROS domain")
    p.add_argument("--live", metavar="PORT", nargs="?", type=_port, const=8765, default=None,
                   help="serve the run to Foxglove (WebSocket, default port 8765; 0: a free "
                   "one) from its own process, like dualfuel live")
    p.add_argument("--live-host", metavar="HOST", default="127.0.0.1",
                   help="address the --live server binds (default 127.0.0.1, this machine only)")
    p.add_argument("--xcp", metavar="[HOST:]PORT", nargs="?", const="127.0.0.1:5555",
                   default=None, help="serve the ECU to XCP masters on TCP (default "
                   "127.0.0.1:5555; port 0 picks a free one); writes DIR/ecu.a2l before the "
                   "first cycle")
    p.add_argument("--mdf4", action="store_true",
                   help="also export each bag to DIR/bag/<controller>.mf4 (MDF4)")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("a2l", help="write the ECU's A2L file (XCP measurements, characteristics)",
                       description="Generate the A2L (ASAM MCD-2 MC) description of the ECU "
                       "that dualfuel run --xcp serves: MEASUREMENTs of every per-cycle signal "
                       "(per cylinder with several), CHARACTERISTICs of the calibration table, "
                       "IF_DATA XCP for TCP.")
    p.add_argument("--out", metavar="FILE", default=None,
                   help="A2L file to write (default: standard output)")
    p.add_argument("--cylinders", type=_positive_int, default=1,
                   help="cylinders of the ECU (default 1)")
    p.add_argument("--case", metavar="CASE", default=None,
                   help="take the number of cylinders from this case file")
    p.add_argument("--xcp", metavar="[HOST:]PORT", default="127.0.0.1:5555",
                   help="the slave's address written to IF_DATA XCP")
    p.set_defaults(func=_cmd_a2l)

    p = sub.add_parser("export", help="export a run's bag to MDF4 (asammdf) or CSV",
                       description="Write every per-cycle topic of a bag as a channel with its "
                       "unit and a comment, timestamps the simulated time; the cylinder-pressure "
                       "traces in a channel group of their own over crank angle.")
    p.add_argument("bag", help="bag folder, e.g. out/case1/bag/adaptive")
    p.add_argument("--mdf4", metavar="OUT.mf4", default=None, help="MDF4 file to write")
    p.add_argument("--csv", metavar="OUT.csv", default=None,
                   help="CSV file to write (per-cycle channels; traces in OUT_traces.csv)")
    p.add_argument("--namespace", metavar="NS", default="", type=_namespace,
                   help="the namespace the run used (dualfuel run --namespace)")
    p.add_argument("--cylinders", type=_positive_int, default=None,
                   help="cylinders of the run (default: read from the bag's topics)")
    p.set_defaults(func=_cmd_export)

    p = sub.add_parser("sweep", help="many closed-loop scenarios from a sweep file, on Dask",
                       description="Run every scenario of a sweep file (config/sweeps/) with "
                       "every controller in the closed loop without DDS, on an embedded Dask "
                       "LocalCluster or an existing scheduler; write DIR/results.parquet, "
                       "DIR/results.csv, DIR/summary.md and DIR/figures/. Rerunning resumes: "
                       "finished scenarios (DIR/parts/) are kept.")
    p.add_argument("sweep", help="sweep file (YAML), e.g. config/sweeps/table4_closed_loop.yaml")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output folder (default out/sweeps/<sweep name>)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                       help="worker processes of the embedded LocalCluster "
                       "(default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("report",
                       help="reproduce the paper: calibration, all cases, noise test, REPORT.md",
                       description="Run the calibration, the six cases of Table A for both "
                       "controllers and the noise test through the ROS graph; write DIR/REPORT.md "
                       "and the figures (Fig. 4, Fig. 7 a-f, Fig. 8) to DIR/figures/.")
    p.add_argument("--out", metavar="DIR", default="out/report",
                   help="output folder (default out/report)")
    p.add_argument("--quick", action="store_true",
                   help="shortened runs and a small calibration (for tests)")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("bench",
                       help="measure the plant and the node network against their targets",
                       description="Plant cost, the closed loop without ROS, through the ROS "
                       "graph (both executors, --processes), real-time SOI delays at 1500 rpm, "
                       "calibration times and peak memory, with targets; printed and saved as "
                       "JSON.")
    p.add_argument("--quick", action="store_true", help="fewer cycles (a minute instead of ~15)")
    p.add_argument("--realtime-cycles", type=_positive_int, default=None,
                   help="cycles of the real-time measurement (default 10000; --quick 250)")
    p.add_argument("--out", default="out/bench/bench.json",
                   help="JSON file (default out/bench/bench.json)")
    p.add_argument("--only", choices=["analyzer", "live", "plant"], default=None,
                   help="live: only the real-time SOI delays without and with --live and a "
                   "subscribed Foxglove client (5 rounds of 7 arrangements, 2 of them with "
                   "--processes, in alternating order, 500 cycles each, --quick 250, or "
                   "--realtime-cycles; the verdict on medians of per-round paired ratios); plant: "
                   "only the plant's figures (cycles/s, kernel alone, operation-count floor, "
                   "plant / kernel alone and the cycle's parts); analyzer: only the combustion "
                   "analyzer's (compiled and numpy reference in alternation, and the plant's "
                   "cycle for the ratio)")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("echo", help="print a topic's messages as YAML (like ros2 topic echo)")
    p.add_argument("topic", help="topic name, e.g. /engine/ca50")
    p.add_argument("--once", action="store_true", help="print one message and exit")
    p.add_argument("-n", type=_positive_int, default=None, help="print N messages and exit")
    p.add_argument("--wait", type=float, default=10.0,
                   help="seconds to wait for the topic to appear")
    p.add_argument("--namespace", metavar="NS", default="", type=_namespace,
                   help="resolve relative topic names (engine/ca50) and /clock as a graph run "
                   "with dualfuel run --namespace NS names them")
    p.set_defaults(func=_cmd_echo)

    p = sub.add_parser("live", help="serve a running graph to Foxglove (WebSocket server)",
                       description="Attach to the graph running in this ROS domain and serve it "
                       "over the Foxglove WebSocket protocol: every topic as a channel named as "
                       "the ROS topic (ros2msg/cdr), a p-theta channel per cylinder-pressure "
                       "trace, the ECU's characteristics as parameters (CA50_ref_offset). Open "
                       "ws://HOST:PORT in Foxglove with config/foxglove/dualfuel.json.")
    p.add_argument("--port", type=_port, default=8765,
                   help="port (default 8765; 0: a free one, printed)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1, this machine only; 0.0.0.0: every "
                   "interface)")
    p.add_argument("--namespace", metavar="NS", default="", type=_namespace,
                   help="serve the graph run with dualfuel run --namespace NS (its topics "
                   "/NS/..., plus /diagnostics); default: every topic of the domain")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.add_argument("--nice", type=_niceness, metavar="N", default=0,
                   help="lower this process's CPU priority by N (niceness 0-19, default 0; "
                   "idle: Linux's SCHED_IDLE, below any niceness, or 19 where not allowed; "
                   "dualfuel run --live uses idle) so that the graph's processes run first")
    p.add_argument("--forward", choices=["after-soi", "at-once"], default="after-soi",
                   help="when received messages go to the clients: after-soi (default) right "
                   "after each SOI command (or every 0.5 s without one), so that the server's "
                   "and the viewers' work stays out of the ECU's IVC -> SOI window; at-once: as "
                   "each arrives")
    p.add_argument("--source", choices=["dds", "stdin"], default="dds",
                   help="where the graph's messages come from: dds (default) the server's own "
                   "DDS readers, one per channel a client subscribes to; stdin: a dualfuel run "
                   "--live recorder writing them to this process's stdin (what run --live uses: "
                   "the graph's topics then have no reader more than without --live)")
    p.set_defaults(func=_cmd_live)

    p = sub.add_parser("record", help="record topics to a rosbag2 (like ros2 bag record)")
    p.add_argument("topics", nargs="*", help="topics to record")
    p.add_argument("-a", "--all", action="store_true", help="record every topic")
    p.add_argument("-o", "--output", default=None,
                   help="bag folder (default rosbag2_<date>_<time>)")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.add_argument("--namespace", metavar="NS", default="", type=_namespace,
                   help="resolve relative topic names (engine/ca50) and /clock as a graph run "
                   "with dualfuel run --namespace NS names them")
    p.set_defaults(func=_cmd_record)
    return parser


def main(argv=None) -> int:
    """Run the ``dualfuel`` subcommand named in ``argv``.

    SIGTERM ends a run as Ctrl-C does. A user error (bad case file or argument) is printed as
    one line on stderr.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: the subcommand's (0 on success), 2 for a user error, 130 when interrupted.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    # SIGTERM ends a run like Ctrl-C: nodes stopped, bags closed; neither interrupts a callback
    previous = interrupts.install()
    try:
        return args.func(args)
    except (UserError, ValueError) as exc:
        print(f"dualfuel {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        print(f"dualfuel {args.command}: interrupted; every node stopped, bags closed",
              file=sys.stderr)
        return 130
    finally:
        interrupts.restore(previous)


if __name__ == "__main__":
    sys.exit(main())
