"""Host-timing benchmarks the tests no longer assert: heartbeat arrival, live view rate, 1 kHz loss.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Run: .venv/bin/python benchmarks/bench_host_timing.py [--seconds 20] [--stress 2]
[--json PATH].
--stress N runs `nice -n 19 stress --cpu N` alongside, as a busy CI machine would.
docs/cli.md, "Performance", quotes its output. Not a test: the figures depend on the
machine and its load; the tests check the same behaviour in device ticks.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import os
import shutil
import statistics
import subprocess
import sys
import time

import can
from _common import Report, add_json_argument
from bench_link import telemetry
from smactl.sim.sitl import Sitl
from smactl.wire import codec as p


@contextlib.contextmanager
def cpu_load(workers: int, niceness: int = 19, own_session: bool = False):
    """`stress --cpu workers` alongside. In a session of its own it is, with the kernel's
    autogroups, a group as heavy as this whole process's session, whatever its nice."""
    if not workers:
        yield
        return
    if shutil.which("stress") is None:  # nice would run without it and say nothing
        raise SystemExit("no `stress` on PATH (apt-get install stress), or --stress 0")
    proc = subprocess.Popen(["nice", "-n", str(niceness), "stress", "--cpu", str(workers)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=own_session)
    try:
        time.sleep(1.0)  # let the workers start
        yield
    finally:
        proc.terminate()  # stress passes SIGTERM on to its workers
        proc.wait(timeout=10)


def heartbeat_intervals(seconds: float) -> dict:
    """Host receive-time spacing of the CAN heartbeat (can_heartbeat_ms = 100) over slcan."""
    with Sitl("--realtime", "--uart", "none", "--can", "pty") as s:
        bus = can.Bus(interface="slcan", channel=s.can, bitrate=500000, sleep_after_open=0)
        hb = p.can_id(p.PARAMS["can_node_id"].default, "heartbeat")
        stamps = []
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            m = bus.recv(timeout=0.5)
            if m is not None and m.arbitration_id == hb:
                stamps.append(m.timestamp)
        bus.shutdown()
    gaps = sorted(1000 * (b - a) for a, b in itertools.pairwise(stamps))
    return {"heartbeats": len(stamps), "min_ms": round(gaps[0], 1),
            "p50_ms": round(statistics.median(gaps), 1), "max_ms": round(gaps[-1], 1),
            "outside_50_300_ms": sum(not 50 < g < 300 for g in gaps)}


def live_rate(seconds: float) -> dict:
    """Frames the headless live view draws per second (its target is 25)."""
    with Sitl("--realtime") as s:
        r = subprocess.run([sys.executable, "-m", "smactl.cli", "-d", s.uart, "live",
                            "--duration", str(seconds)], capture_output=True, text=True,
                           timeout=seconds + 60, env={**os.environ, "MPLBACKEND": "Agg"},
                           check=True)
    frames = int(r.stderr.split()[0])
    return {"frames": frames, "per_s": round(frames / seconds, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--stress", type=int, default=0, metavar="N",
                    help="CPU hogs (stress --cpu N) running alongside")
    add_json_argument(ap)
    args = ap.parse_args()
    report = Report(args)
    with cpu_load(args.stress):
        print(f"load: stress --cpu {args.stress}" if args.stress else "load: none added")
        report.add("can_heartbeat", heartbeat_intervals(args.seconds),
                   "CAN heartbeat, host receive spacing")
        report.add("live_view", live_rate(args.seconds), "live view, headless")
        with Sitl("--realtime") as s:
            report.add("pty_1khz", telemetry(s.uart, args.seconds), "pty, 1 kHz, all 14 signals")
    report.write()


if __name__ == "__main__":
    main()
