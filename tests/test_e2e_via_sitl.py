"""Same numbers through the wire: the paper's high-speed run via the SITL vs closed_loop.run.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import numpy as np
import pytest
from smactl import closed_loop, via_sitl

GAINS = closed_loop.PAPER_TDESMC


@pytest.fixture(scope="module")
def runs():
    wire = via_sitl.run("tdesmc", GAINS, "high", seed=1)
    return wire, closed_loop.run("tdesmc", GAINS, "high", seed=1)


def test_reference_and_telemetry_are_exact(runs):
    wire, local = runs
    assert np.array_equal(wire["theta_ref"], local["theta_ref"])  # bit for bit, every tick
    assert wire["telemetry_dropped"] == 0 and len(wire["u"]) == 6000


def test_errors_agree_closely(runs):
    wire, local = runs
    assert wire["rms"] == pytest.approx(local["rms"], rel=0.15)  # the start-up difference (see the xfail)
    assert wire["max"] == pytest.approx(local["max"], rel=0.15)  # the start-up difference (see the xfail)
    # After the start-up transient the two loops track the same plant to within 0.05 deg.
    assert np.max(np.abs(wire["theta_true"][3000:] - local["theta_true"][3000:])) < 0.05


@pytest.mark.xfail(strict=True, reason="the firmware starts its law from the measured angle and "
                   "zero current (firmware/app/state.c ACTION_RUN), sim/loop.c from the "
                   "reference angle and the holding current; and io_adc_angle scales by Q8.24 "
                   "(0.0183 -> 307021/2^24) where rig_angle_q16 uses Q0.32 (docs/cli.md)")
def test_errors_are_identical_to_the_last_digit(runs):
    wire, local = runs
    assert (wire["rms"], wire["max"]) == (local["rms"], local["max"])
