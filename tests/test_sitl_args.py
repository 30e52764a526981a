"""SITL command line: untrusted numbers are refused, real-time scheduling is reported.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import os
import subprocess

import pytest
from smactl.sitl import SITL, Sitl


@pytest.mark.parametrize("args", [["--ticks", "12x"], ["--ticks", "-1"], ["--seed", ""],
                                  ["--sched-fifo", "100"], ["--uart", "tcp:70000"]])
def test_bad_numbers_are_refused_with_a_clear_error(args):
    r = subprocess.run([str(SITL), *args], capture_output=True, text=True, timeout=10,
                       check=False)
    assert r.returncode == 2 and r.stderr.startswith("sitl: bad number")


def test_sched_fifo_is_applied_or_refused_with_the_reason():
    with Sitl("--realtime", "--uart", "none", "--sched-fifo", "10", "--ticks", "50") as sitl:
        report = sitl.scheduling
        assert sitl.wait() == 0
    if os.geteuid() == 0:
        assert report == "SCHED_FIFO 10"
    else:
        assert report.startswith("SCHED_FIFO refused: ")
