"""The feed-forward profile on the STM32F405 image under QEMU: the law with the profile
playing is bit-exact with the host's closed loop, every tick.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import subprocess

import numpy as np
import pytest
from smactl.sim import closed_loop
from smactl.study import via_qemu, via_sitl
from system_packages import needs_arm_gcc_and_qemu
from test_ffwd_devices import model_like_profile

pytestmark = needs_arm_gcc_and_qemu


SETTLE_S = 3.0  # a short settle: the runs are compared tick for tick, a longer one adds nothing


@pytest.fixture(scope="module", autouse=True)
def image():
    done = subprocess.run(["make", "-s", "PORT=stm32f4"], cwd=via_qemu.ROOT,
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout + done.stderr


@pytest.mark.parametrize("law", ["tdesmc", "pid"])
@pytest.mark.slow
def test_the_emulated_stm32f405_plays_the_profile_as_the_host_loop(law):
    """The paper's high-speed run with a profile of the law's own shape (half its current
    without one): theta_d, the measured angle, u and the true angle identical every tick,
    and u differs from the run without the profile. Mutations caught: the app's player
    ignoring the hold (the profile starts with the settle), cobs_encode's DSP zero finder
    reading the wrong GE bits (frames lost)."""
    gains = closed_loop.DEFAULT_GAINS[law]
    profile = model_like_profile(law)
    wire = via_qemu.run(law, gains, "high", seed=1, settle_s=SETTLE_S, ffwd=profile)
    local = closed_loop.run(law, gains, "high", seed=1, settle_s=SETTLE_S, ffwd=profile)
    assert wire["telemetry_dropped"] == 0 and len(wire["u"]) == 6000
    for key in via_sitl.COMPARED:
        assert np.array_equal(wire[key], local[key]), key
    plain = closed_loop.run(law, gains, "high", seed=1, settle_s=SETTLE_S)
    assert not np.array_equal(local["u"], plain["u"])
