"""The --log of hold, run and stream carries the telemetry signal ffwd, after the columns
it had, and the readers of logs read it as before.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import signal

import numpy as np
import pytest
from smactl import cli
from smactl.device.signals import STOP_SIGNALS
from smactl.sim.sitl import Sitl
from smactl.wire import logio
from smactl.wire.ffwd import Profile

OLD_COLUMNS = ["seq", "tick", "dropped", "theta_d", "theta", "theta_raw", "e", "u", "state",
               "mode", "fault"]
PROFILE = Profile.from_amps(np.linspace(0.1, 0.5, 40), 16)


@pytest.fixture
def main():
    """cli.main in process, the CLI's signal handlers put back after."""
    saved = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}
    yield cli.main
    for sig, handler in saved.items():
        signal.signal(sig, handler)


def test_a_run_log_has_the_played_profile_in_its_ffwd_column(tmp_path, capsys, main):
    """`run MOVES --ffwd P.csv --log L.csv` on the SITL: the header is the old columns,
    then ffwd; during the trajectory the column is the profile tick for tick
    (Profile.at_ticks, exact), 0 once stopped. Mutations caught: ffwd left out of
    LOG_SIGNALS (no column), the writer's columns not in the device's bit order
    (_columns: ffwd among the old ones)."""
    moves, profile_csv, log = tmp_path / "moves.csv", tmp_path / "p.csv", tmp_path / "log.csv"
    moves.write_text("to_deg,seconds\n22,0.3\n20,0.3\n")
    PROFILE.save(profile_csv)
    with Sitl("--realtime") as sitl:
        assert main(["-d", sitl.uart, "run", str(moves), "--settle", "0.2", "--ffwd",
                     str(profile_csv), "--log", str(log)]) == 0
    words = capsys.readouterr().out.split()  # played N ticks from device tick T ...
    ticks, start = int(words[1]), int(words[6])
    assert log.read_text().splitlines()[0].split(",") == [*OLD_COLUMNS, "ffwd"]
    data = logio.read_log(log, need=("tick", "ffwd"))
    window = {int(t): f for t, f in zip(data["tick"], data["ffwd"], strict=True)
              if 0 <= t - start < ticks}
    assert len(window) == ticks
    assert [window[start + k] for k in range(ticks)] == PROFILE.at_ticks(ticks).tolist()
    assert data["ffwd"][-1] == 0.0  # the last record: the disarm's tick


def test_a_hold_log_has_a_zero_ffwd_column_and_the_old_readers_read_it(tmp_path, main):
    """`hold 20 --duration 0.3 --log L.csv`: an ffwd column of zeros (a hold plays no
    profile), and `plot`, which picks its columns by name, reads the log as before.
    Mutation caught: ffwd left out of LOG_SIGNALS (read_log: the log has no ffwd
    column)."""
    log, png = tmp_path / "log.csv", tmp_path / "log.png"
    with Sitl("--realtime") as sitl:
        assert main(["-d", sitl.uart, "hold", "20", "--duration", "0.3", "--log",
                     str(log)]) == 0
    data = logio.read_log(log, need=("theta_d", "u", "ffwd"))
    assert len(data["ffwd"]) > 200 and set(data["ffwd"].tolist()) == {0.0}
    assert main(["plot", str(log), "--out", str(png)]) == 0
    assert png.stat().st_size > 0
