"""The whole test suite again and again under CPU load, until a run fails: a soak for stalls.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Run: .venv/bin/python benchmarks/bench_loaded_suite.py [--runs 10] [--stress 2] [--workers 2]
[--out DIR] [--json PATH].
`stress --cpu N` runs at normal priority in a session of its own for the whole check; each
run is `pytest -q tests` with its output in DIR/run_K.log, and one line per run (result,
wall time, load average) goes to stdout and DIR/summary.txt. --workers N runs it as `make
test` does, on N pytest-xdist workers by file (0: one process). It stops at the first failed
run. Not a test: how long a loaded suite takes depends on the machine. Where the check
stood: docs/studies/2026-12-18-benchmark-figures.md.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys
import time

from _common import Report, add_json_argument
from bench_host_timing import cpu_load

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--stress", type=int, default=2, help="stress --cpu workers (0: none)")
    ap.add_argument("--workers", type=int, default=0,
                    help="pytest-xdist workers by file, as make test (0: one process)")
    ap.add_argument("--out", type=pathlib.Path, default=ROOT / "out" / "loaded-suite")
    add_json_argument(ap)
    args = ap.parse_args()
    report = Report(args)
    runs = report.add("runs", [], show=False)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.workers < 0:
        ap.error("--workers must be >= 0")
    workers = ["-n", str(args.workers), "--dist", "loadfile"] if args.workers else []
    passed = 0
    with cpu_load(args.stress, niceness=0, own_session=True), \
            open(args.out / "summary.txt", "a") as summary:
        for k in range(1, args.runs + 1):
            start = time.monotonic()
            with open(args.out / f"run_{k}.log", "w") as log:
                rc = subprocess.call([sys.executable, "-m", "pytest", "-q", "tests",
                                      "-p", "no:cacheprovider", *workers], cwd=ROOT, stdout=log,
                                     stderr=subprocess.STDOUT)
            last = (args.out / f"run_{k}.log").read_text().strip().splitlines()[-1:]
            line = (f"run {k}: exit {rc}, {time.monotonic() - start:.0f} s, "
                    f"{last[0] if last else 'no output'}, load average "
                    f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")
            print(line, flush=True)
            summary.write(line + "\n")
            runs.append({"run": k, "exit": rc, "seconds": round(time.monotonic() - start),
                         "summary": last[0] if last else None,
                         "load_average": [round(x, 1) for x in os.getloadavg()]})
            if rc != 0:
                break
            passed += 1
    print(f"{passed} of {args.runs} runs in a row passed under stress --cpu {args.stress}")
    report.add("passed_in_a_row", passed, show=False)
    report.write()
    return 0 if passed == args.runs else 1


if __name__ == "__main__":
    sys.exit(main())
