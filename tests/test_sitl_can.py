"""SITL CAN over slcan on a pty with python-can: heartbeat, parameters, state, estop, DBC.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import contextlib
import os
import pathlib
import re
import time
import tty

import can
import cantools
import pytest
from smactl.link import transport
from smactl.sim.sitl import Sitl
from smactl.wire import codec as p

DBC = pathlib.Path(__file__).resolve().parents[1] / "firmware/app/generated/smactl.dbc"
NODE = p.PARAMS["can_node_id"].default
SLCAN_FRAME = re.compile(rb"t[0-9A-F]{3}[0-8](?:[0-9A-F]{2})*")


@pytest.fixture
def bus():
    with Sitl("--realtime", "--uart", "none", "--can", "pty") as s:
        b = can.Bus(interface="slcan", channel=s.can, bitrate=500000, sleep_after_open=0)
        yield b
        b.shutdown()


def receive(bus, name, timeout=1.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = bus.recv(timeout=0.05)
        if m is not None and m.arbitration_id == p.can_id(NODE, name):
            return m
    raise TimeoutError(name)


def fields(m):
    return p.decode_can(m.arbitration_id, bytes(m.data))[2]


def send(bus, name, **fields):
    bus.send(can.Message(arbitration_id=p.can_id(NODE, name), data=p.encode_can(name, **fields),
                         is_extended_id=False))


def test_heartbeat_decodes_with_the_dbc(bus):
    """Every field of a heartbeat as the DBC decodes it, with no field zero by default.

    The period is counted in device ticks by tests/test_can_periods.py; host receive times
    depend on the machine's load, so they are measured by benchmarks/bench_host_timing.py.
    Mutation tried: the DBC's heartbeat fault signal moved from bit 32 to bit 40 fails.
    """
    db = cantools.database.load_file(str(DBC))
    for name, value in (("mode", "traj"), ("law", "pid")):
        param = p.PARAMS[name]
        send(bus, "param_write", id=param.id, type=param.type_tag, reserved=0,
             value=param.values.index(value))
        assert fields(receive(bus, "param_value"))["status"] == 0
    bus.send(can.Message(arbitration_id=p.can_id(NODE, "estop"), data=bytes(8),
                         is_extended_id=False))
    while (m := receive(bus, "heartbeat")) and fields(m)["state"] != p.STATES.index("fault"):
        pass
    assert len(m.data) == 8 and not m.is_extended_id
    decoded = db.decode_message(m.arbitration_id, m.data)
    assert decoded == {"state": p.STATES.index("fault"), "mode": p.PARAMS["mode"].values.index(
        "traj"), "law": p.PARAMS["law"].values.index("pid"), "flags": 0,
        "fault": 1 << p.FAULTS.index("estop")}


def test_generic_parameter_access(bus):
    lam = p.PARAMS["lambda1"]
    send(bus, "param_write", id=lam.id, type=lam.type_tag, reserved=0, value=lam.to_raw(6.5))
    ans = fields(receive(bus, "param_value"))
    assert ans == {"id": lam.id, "type": lam.type_tag, "status": 0, "value": lam.to_raw(6.5)}
    send(bus, "param_write", id=lam.id, type=lam.type_tag, reserved=0, value=lam.to_raw(5000))
    ans = fields(receive(bus, "param_value"))
    assert p.ERRORS[ans["status"]] == "out_of_range" and ans["value"] == lam.to_raw(6.5)
    send(bus, "param_read", id=p.PARAMS["i_max"].id)
    assert fields(receive(bus, "param_value"))["value"] == p.to_q16(2.0)


def test_state_requests_telemetry_and_estop(bus):
    send(bus, "param_write", id=p.PARAMS["can_telem_ms"].id, type=p.PARAMS["can_telem_ms"].type_tag,
         reserved=0, value=10)
    receive(bus, "param_value")
    send(bus, "setpoint", angle=p.to_q16(18))
    send(bus, "set_state", action=transport.CAN_ACTIONS["arm"])
    send(bus, "set_state", action=transport.CAN_ACTIONS["run"])
    deadline = time.monotonic() + 1
    while time.monotonic() < deadline:
        send(bus, "set_state", action=transport.CAN_ACTIONS["run"])  # feeds the watchdog too
        hb = fields(receive(bus, "heartbeat"))
        if hb["state"] == p.STATES.index("running"):
            break
    assert hb["state"] == p.STATES.index("running")
    assert fields(receive(bus, "telem_angle"))["theta_d"] == p.to_q16(18)
    bus.send(can.Message(arbitration_id=p.can_id(NODE, "estop"), data=bytes(8),
                         is_extended_id=False))
    for _ in range(5):
        hb = fields(receive(bus, "heartbeat"))
        if hb["state"] == p.STATES.index("fault"):
            break
    assert p.fault_names(hb["fault"]) == ["estop"]


def test_a_host_that_stops_reading_gets_whole_frames_only():
    """A host that reads nothing for a while lets the pty fill; every line it then reads is
    a whole slcan frame (lost ones are lost whole, as on a bus). Mutation caught:
    hal_can_send writing straight to the pty (a full pty takes part of a line, and the host
    reads cut and merged frames)."""
    with Sitl("--realtime", "--uart", "none", "--can", "pty") as s:
        fd = os.open(s.can, os.O_RDWR | os.O_NOCTTY)
        try:
            tty.setraw(fd)
            os.write(fd, b"O\r")
            for name in ("can_telem_ms", "can_heartbeat_ms"):
                param = p.PARAMS[name]
                data = p.encode_can("param_write", id=param.id, type=param.type_tag,
                                    reserved=0, value=1)
                frame = f"t{p.can_id(NODE, 'param_write'):03X}{len(data)}{data.hex().upper()}"
                os.write(fd, frame.encode() + b"\r")
            time.sleep(1.0)  # ~3 frames a tick: three times what a pty holds
            os.set_blocking(fd, False)
            got = bytearray()
            for _ in range(20):  # drain it, then read on: what followed the full pty too
                with contextlib.suppress(BlockingIOError):
                    while chunk := os.read(fd, 65536):
                        got += chunk
                time.sleep(0.01)
        finally:
            os.close(fd)
    ended = bytes(got).rpartition(b"\r")[0]  # the last line may still be on its way
    lines = [x for x in ended.split(b"\r") if x not in (b"", b"z")]
    assert len(lines) > 100  # a full pty's worth: a few hundred lines, of thousands sent
    bad = [x for x in lines if not SLCAN_FRAME.fullmatch(x)
           or len(x) != 5 + 2 * int(x[4:5].decode(), 16)]
    assert not bad, bad[:3]
