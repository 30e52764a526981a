"""Counter wraps: device time, telemetry sequence and command sequence cross 2^32 (2^8)
in a short run of the wrap build (build/native/sitl_wrap starts them 5000 ticks early).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import itertools
import re
import subprocess
import sys

import numpy as np
import pytest
from smactl.device import api
from smactl.sim.sitl import ROOT, Sitl
from smactl.wire import codec as p
from smactl.wire import logio

WRAP = 1 << 32
SITL_WRAP = ROOT / "build" / "native" / "sitl_wrap"


@pytest.fixture
def wrap_uart():
    with Sitl("--realtime", binary=SITL_WRAP) as s:
        yield s.uart


def ticks_to_wrap(uart):
    with api.connect(uart) as dev:
        tick = dev.status()["tick"]
    left = (WRAP - tick) % WRAP
    assert 1500 < left <= 5000, f"device tick {tick}: not just before the wrap"
    return left


@pytest.mark.slow
def test_stream_from_the_cli_plays_and_logs_across_the_wrap(wrap_uart, tmp_path):
    """The CLI's stream, flow control and log end, and the log's tick and seq columns,
    across both u32 wraps. Before the host compared ticks modulo 2^32 this failed at the
    wrap with "'I' format requires 0 <= number <= 4294967295" (start_tick past 2^32)."""
    count = ticks_to_wrap(wrap_uart) + 1500
    angles = [round(20.0 + 5.0 * np.sin(k / 300), 4) for k in range(count)]
    path = tmp_path / "s.csv"
    path.write_text("".join(f"{a:.4f}\n" for a in angles))
    out = tmp_path / "log.csv"
    r = subprocess.run([sys.executable, "-m", "smactl.cli", "-d", wrap_uart, "stream",
                        str(path), "--settle", "0", "--log", str(out)],
                       capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode == 0, r.stderr
    start = int(re.search(r"from device tick (\d+)", r.stdout)[1])
    log = logio.read_log(out)
    ticks, seqs = log["tick"] % WRAP, log["seq"] % WRAP
    assert np.all(np.diff(ticks) % WRAP == 1) and np.all(np.diff(seqs) % WRAP == 1)
    assert ticks.max() > WRAP - 1000 and ticks.min() < 1000  # the tick wrap is in the log
    assert seqs.max() > WRAP - 1000 and seqs.min() < 1000  # and the sequence wrap
    played = {int(t): v for t, v in zip(ticks, log["theta_d"], strict=True)
              if (int(t) - start) % WRAP < count}
    assert len(played) == count  # every setpoint, on consecutive ticks across the wrap
    expected = [p.to_q16(a) / 65536 for a in angles]
    assert [played[(start + k) % WRAP] for k in range(count)] == expected
    assert np.all(log["fault"] == 0) and log["state"][-1] == 0


@pytest.mark.slow
def test_trajectory_and_commands_across_the_wrap(wrap_uart):
    """A trajectory whose playback spans the tick wrap ends on time, and 300 commands
    cross the host's u8 command sequence (duplicate suppression must not swallow one)."""
    with api.connect(wrap_uart) as dev:
        # The link watchdog is tested in test_sitl_safety; here a host starved for over its
        # default 500 ms (the suite beside stress --cpu 2) faulted link_lost mid-run.
        dev.params.set("link_timeout_ms", 5000)
        for _ in range(300):
            assert dev.params.get("lambda1") == p.PARAMS["lambda1"].held_default
        left = (WRAP - dev.status()["tick"]) % WRAP
        records = dev.subscribe()
        dev.start_telemetry(("theta_d", "fault"), 1)
        moves = [(25.0, left / 1000 + 0.3), (20.0, 0.5)]
        result = dev.run(moves, start=20.0, settle_s=0.0)
        end = dev.status()["tick"]
        dev.stop_telemetry()
        dev.stop()
        dev.disarm()
        got = [records.get(timeout=1) for _ in range(records.queue.qsize())]
    first, last = result.start_tick, (result.start_tick + result.ticks) % WRAP
    assert first > WRAP - 5000 and last < 5000  # playback straddles the wrap
    assert 0 <= api.ticks_until(last, end) < 200  # run returned right after the end
    window = {t.tick: t.values["theta_d"] for t in got
              if api.ticks_until(first, t.tick) >= 0 and api.ticks_until(t.tick, last) >= 0}
    assert len(window) == result.ticks + 1
    path = [window[(first + k) % WRAP] for k in range(result.ticks + 1)]
    assert max(path) == pytest.approx(25.0, abs=1e-3) and path[-1] == 20.0
    assert max(abs(b - a) for a, b in itertools.pairwise(path)) < 0.05  # no jump
    assert all(t.values["fault"] == 0 for t in got)
