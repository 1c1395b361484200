"""The ``dualfuel`` command: ``dualfuel <subcommand> --help`` for each job.

Errors the user can fix (a bad case file, a bad argument) end with one line on stderr and exit
status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys


class UserError(Exception):
    """A problem with the user's input; printed as one line, exit status 2."""


def _cmd_model(args) -> int:
    from dualfuel_ros.bench.model_table import print_model_table
    print_model_table(args.params)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dualfuel", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("model", help="evaluate the CA50 model (Eqn 22) at the Table A points")
    p.add_argument("--params", default=None, help="ROS parameter file with the model coefficients")
    p.set_defaults(func=_cmd_model)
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
