"""The board image's telemetry with a profile playing (firmware/tools/bench_tick.py's
worst case, in Unicorn): the all-signal copy in line carries every signal as the
run-by-run copy does, and the ffwd signal is the profile as ffwd_at plays it.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import pathlib
import subprocess

import numpy as np
import pytest
from smactl.wire import codec as p
from smactl.wire.ffwd import Profile
from system_packages import needs_arm_gcc

import bench_tick

ROOT = pathlib.Path(__file__).resolve().parents[1]
TICKS = 60
pytestmark = needs_arm_gcc


@pytest.fixture(scope="module", autouse=True)
def built() -> None:
    done = subprocess.run(["make", "PORT=stm32f4"], cwd=ROOT, capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0, done.stdout + done.stderr


def telemetry(mask: int) -> list[p.Telemetry]:
    """TICKS frames of the bench's running target with telem_signals set to mask."""
    t = bench_tick.running_target()
    bench_tick.set_param(t, t.address["__bss_end__"] + 64, 200, "telem_signals", mask)
    bench_tick.finish_dma(t, bytearray())
    wire = bytearray()
    for _ in range(TICKS):
        t.call("systick_handler")
        bench_tick.finish_dma(t, wire)
    return bench_tick.telemetry_frames(bytes(wire))


def test_all_signals_in_line_equal_the_copy_run_by_run():
    """The same ticks with all 15 signals (telemetry_tick's copy in line) and with them
    split into two masks (its run-by-run copy): every signal equal in every frame.
    Mutation caught: the in-line copy one signal short (the last, ffwd, is then the
    stack's garbage)."""
    every = (1 << len(p.SIGNALS)) - 1
    low = (1 << (len(p.SIGNALS) // 2)) - 1
    whole, first, second = telemetry(every), telemetry(low), telemetry(every & ~low)
    assert len(whole) == len(first) == len(second) == TICKS
    for w, a, b in zip(whole, first, second, strict=True):
        assert w.tick == a.tick == b.tick and w.raw == {**a.raw, **b.raw}


def test_the_ffwd_signal_is_the_profile_as_ffwd_at_plays_it():
    """The bench's profile (knots 16 ticks apart, no hold) plays from the run's first
    tick: the ffwd signal of the first TICKS frames is Profile.at_ticks_q16(TICKS).
    Mutation caught: the player's ffwd_at called with shift 5 for 16-tick knots."""
    frames = telemetry((1 << len(p.SIGNALS)) - 1)
    played = np.array([f.raw["ffwd"] for f in frames])
    want = Profile(np.array(bench_tick.FFWD_KNOTS, dtype=np.int16), 16).at_ticks_q16(TICKS)
    assert np.array_equal(played, want) and np.any(np.diff(played) != 0)
