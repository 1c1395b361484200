"""The ``dualfuel`` command: ``dualfuel <subcommand> --help`` for each job.

Errors the user can fix (a bad case file, a bad argument) end with one line on stderr and exit
status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys


class UserError(Exception):
    """A problem with the user's input; printed as one line, exit status 2."""


def _cmd_calibrate(args) -> int:
    from dualfuel_ros.bench import calibrate
    from dualfuel_ros.bench.progress import Progress
    progress = Progress("calibrate")
    summary = calibrate.run(args.out, data_csv=args.data, n_points=args.points, seed=args.seed,
                            holdout=args.holdout, params_out=args.params_out, method=args.method,
                            objective=args.objective, max_iter=args.max_iter, progress=progress)
    print(calibrate.render_markdown(summary))
    print(f"wrote {summary['params_file']}, {summary['csv']}, "
          f"{', '.join(summary['figures'].values())} and {args.out}/calibration.md "
          f"in {progress.elapsed():.1f} s")
    return 0


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{value} must be positive")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dualfuel", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("calibrate", help="fit the CA50 model (Eqn 22) to the virtual engine or to a CSV",
                       description="Generate (or read) steady-state data, fit Eqn 22 by gradient descent "
                       "and Levenberg-Marquardt, write the ROS parameter file, the parity plots (Fig. 4) "
                       "and the measurement-error study (Table 4).")
    p.add_argument("--data", metavar="CSV", help="your own data (columns: see README); default: "
                   "generate from the virtual engine")
    p.add_argument("--points", type=_positive_int, default=1054, help="points to generate (default 1054)")
    p.add_argument("--seed", type=int, default=0, help="seed of the data set and hold-out split")
    p.add_argument("--holdout", type=float, default=0.2, help="share of points held out (default 0.2)")
    p.add_argument("--out", default="out/calibration", help="output folder (default out/calibration)")
    p.add_argument("--params-out", metavar="YAML", default=None,
                   help="parameter file to write (default config/params/model_calibrated.yaml)")
    p.add_argument("--method", choices=["gradient-descent", "levenberg-marquardt"],
                   default="gradient-descent", help="fit written to the parameter file")
    p.add_argument("--objective", choices=["soc+ca50", "ca50"], default="soc+ca50",
                   help="fit objective of the written fit (default soc+ca50)")
    p.add_argument("--max-iter", type=_positive_int, default=20000, help="gradient-descent iterations")
    p.set_defaults(func=_cmd_calibrate)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (UserError, ValueError) as exc:
        print(f"dualfuel {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"dualfuel {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
