"""The smactl command line: one entry point, subcommands import their modules lazily.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

from __future__ import annotations

import argparse
import sys

# Exit codes, one per kind of failure (docs/cli.md).
EXIT_OK, EXIT_USAGE, EXIT_ERROR = 0, 2, 1


def _experiment(args: argparse.Namespace) -> int:
    from smactl import experiment

    return experiment.run_paper(args)


def _characterize(args: argparse.Namespace) -> int:
    from smactl import characterize

    return characterize.main(["--out", args.out])


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="smactl", description="Command, tune, log and simulate the smactl SMA controller.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)

    exp = sub.add_parser("experiment", help="rerun the paper's experiments on the simulated rig")
    exp_sub = exp.add_subparsers(dest="which", required=True)
    paper = exp_sub.add_parser("paper", help="Tables 2-4 and Figs. 2, 5, 6, 7, 9 of the paper")
    paper.add_argument("--out", default="out/paper", help="output directory (default: %(default)s)")
    paper.add_argument("--seed", type=int, default=1, help="noise and PSO seed (default: 1)")
    paper.add_argument("--jobs", type=int, default=0, help="worker processes (0 = all cores)")
    paper.add_argument("--pso-iterations", type=int, default=100,
                       help="PSO iterations (paper: 100)")
    paper.set_defaults(func=_experiment)

    sim = sub.add_parser("sim", help="the simulated rig")
    sim_sub = sim.add_subparsers(dest="which", required=True)
    char = sim_sub.add_parser("characterize", help="plant curves: hysteresis, step responses")
    char.add_argument("--out", default="out/characterize")
    char.set_defaults(func=_characterize)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("smactl: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # one line unless --debug; the CLI's contract
        if args.debug:
            raise
        print(f"smactl: {exc}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
