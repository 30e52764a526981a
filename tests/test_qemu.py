"""Processor in the loop: the STM32F405 image on QEMU netduinoplus2, closing the loop
bit-exactly, identifying itself, and failing clearly when its plant stops.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import os
import socket
import subprocess
import sys
import threading
import time
import tomllib

import numpy as np
import pytest
from smactl.link.client import LinkError
from smactl.sim import closed_loop
from smactl.sim.sitl import serve_lockstep
from smactl.study import via_qemu, via_sitl
from smactl.wire import codec as p
from system_packages import needs_arm_gcc_and_qemu

ROOT = via_qemu.ROOT
SETTLE_S = 3.0  # a short settle: the runs are compared tick for tick, a longer one adds nothing
pytestmark = needs_arm_gcc_and_qemu


@pytest.fixture(scope="module", autouse=True)
def image():
    done = subprocess.run(["make", "-s", "PORT=stm32f4"], cwd=ROOT, capture_output=True,
                          text=True, check=False)
    assert done.returncode == 0, done.stdout + done.stderr


class ConstantPlant:
    """Answers every tick with one ADC code."""

    def __init__(self, tmp_path, code=9000):
        self.path = str(tmp_path / "plant.sock")
        self.listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.listener.bind(self.path)
        self.listener.listen(1)
        self.code, self.dacs = code, []
        threading.Thread(target=serve_lockstep, args=(self.listener, self.answer),
                         daemon=True).start()

    def answer(self, tick, dac):
        self.dacs.append(dac)
        return self.code


@pytest.mark.parametrize("law", ["tdesmc", "pid"])
@pytest.mark.slow
def test_paper_run_on_the_emulated_stm32f405_is_identical_to_in_process(law):
    """The paper's high-speed run: theta_d, measured angle, u and true angle, every tick."""
    gains = closed_loop.DEFAULT_GAINS[law]
    wire = via_qemu.run(law, gains, "high", seed=1, settle_s=SETTLE_S)
    local = closed_loop.run(law, gains, "high", seed=1, settle_s=SETTLE_S)
    assert wire["telemetry_dropped"] == 0 and len(wire["u"]) == 6000
    for key in via_sitl.COMPARED:
        assert np.array_equal(wire[key], local[key]), key
    assert (wire["rms"], wire["max"]) == (local["rms"], local["max"])


@pytest.mark.slow
def test_identify_over_the_qemu_uart_reports_port_board_and_version(tmp_path):
    plant = ConstantPlant(tmp_path)
    with via_qemu.Qemu(f"unix:{plant.path}") as q:
        info = q.client().connect()
    assert info["port"] == "stm32f4"
    schema = tomllib.loads((ROOT / "firmware" / "app" / "schema.toml").read_text())
    assert p.format_version(info["firmware_version"]) == schema["protocol"]["firmware_version"]
    assert info["schema_hash"] == p.SCHEMA_HASH
    # The PIL board speaks the rig's codes; its parameter slots are the flash sectors.
    assert (info["adc_full_scale"], info["dac_full_scale"], info["nvm_slot_size"]) == \
        (16383, 16382, 128 * 1024)
    assert plant.dacs[0] == 8191  # tick 1 carries the zero-current code


@pytest.mark.slow
def test_smactl_info_works_against_the_emulated_board(tmp_path):
    plant = ConstantPlant(tmp_path)
    q = via_qemu.Qemu(f"unix:{plant.path}")
    try:
        q.port.close()  # the CLI opens the one connection itself
        q.port = None
        done = subprocess.run([sys.executable, "-m", "smactl.cli", "-d", q.uart, "info"],
                              capture_output=True, text=True, timeout=60, check=False,
                              env={**os.environ, "PYTHONPATH": str(ROOT / "host")})
    finally:
        q.stop()
    assert done.returncode == 0, done.stderr
    assert "stm32f4" in done.stdout and "dac_full_scale" in done.stdout


@pytest.mark.slow
def test_a_plant_that_stops_answering_ends_the_run_with_a_message(monkeypatch):
    """The paper's plant goes silent 1000 ticks into the run: the host says so and ends."""
    monkeypatch.setattr(via_sitl, "STALL_S", 2.0)
    silent = threading.Event()
    answer = via_sitl.LockstepPlant.answer

    def stalling(self, tick, dac):
        if self.live_from is not None and tick > self.live_from + 1000:
            silent.wait()
        return answer(self, tick, dac)

    monkeypatch.setattr(via_sitl.LockstepPlant, "answer", stalling)
    try:
        with pytest.raises(TimeoutError, match=r"after \d+ ticks: the port or its plant "
                                               "stopped answering"):
            via_qemu.run("tdesmc", closed_loop.DEFAULT_GAINS["tdesmc"], "high", seed=1)
    finally:
        silent.set()


@pytest.mark.slow
def test_garbage_on_the_host_uart_does_not_stall_the_tick(tmp_path):
    """20 kB of noise into USART1: the link counts the junk, no tick overran its budget
    while it was parsed (the device's own count, on QEMU's instruction clock), the
    plant was served 500 ticks more, and the link still answers. The old test counted
    ticks served in a second of wall time, which a loaded host decides."""
    plant = ConstantPlant(tmp_path)
    with via_qemu.Qemu(f"unix:{plant.path}") as q:
        c = q.client()
        junk = bytes(np.random.default_rng(1).integers(0, 256, 20_000, dtype=np.uint8))
        q.port.write(junk + b"\x00")
        deadline = time.monotonic() + 120  # only a stalled device takes this long

        def stats_when_answered() -> dict:
            """The device's counters; on a loaded host, emulated parsing of the junk may
            outlast one exchange's 6.6 s of retransmissions, so ask again: the tick's
            budget, not the host's patience, is what this test judges."""
            while True:
                try:
                    return c.command("stats")
                except LinkError:
                    assert time.monotonic() < deadline, "the link never answered again"

        while (stats := stats_when_answered())["rx_cobs"] + stats["rx_crc"] + stats["rx_size"] <= 10:
            assert time.monotonic() < deadline, stats
        served = len(plant.dacs)
        while len(plant.dacs) < served + 500:
            assert time.monotonic() < deadline, len(plant.dacs) - served
            time.sleep(0.01)
        stats = c.command("stats")
        assert c.command("heartbeat")["fault"] == 0
    assert stats["overruns"] == 0, stats
