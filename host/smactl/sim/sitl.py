"""Run the native SITL (build/native/sitl), link to it, and serve external plants to it in lockstep.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

docs/external-plant.md specifies the lockstep interface that serve_external_plant speaks.
smactl.sitl is this module's stable public name.
"""

from __future__ import annotations

import copy
import os
import pathlib
import socket
import struct
import subprocess
import tempfile
from typing import Self

from smactl.link.client import Client
from smactl.link.transport import UNIX_PREFIX, SerialLink, open_port
from smactl.wire.errors import NoDeviceError
from smactl.wire.ffwd import Profile

ROOT = pathlib.Path(__file__).resolve().parents[3]
SITL = ROOT / "build" / "native" / "sitl"
HELLO = b"SMAX" + struct.pack("<HH", 1, 0)
__all__ = ["HELLO", "ROOT", "SITL", "Profile", "SimLink", "Sitl", "serve_external_plant",
           "serve_lockstep", "write_plant_params"]


def write_plant_params(path: str | os.PathLike, params=None, **overrides: float) -> None:
    """The simulated rig's parameters (params, a RigParams, by default sim/params.toml)
    as the SITL's flat file."""
    from smactl.sim.plant import RigParams  # needs the compiled plant extension

    p = copy.deepcopy(params) if params is not None else RigParams.from_file()
    p.update(**overrides)
    lines = [f"plant.{k} = {v!r}" for k, v in p.plant.items()]
    lines += [f"rig.{k} = {v!r}" for k, v in p.rig.items() if k != "seed"]
    lines.append(f"rig.noise_rms = {p.noise_rms()!r}")
    pathlib.Path(path).write_text("\n".join(lines) + "\n")


class Sitl:
    """One SITL process; args are extra command-line options (see `sitl --help`).

    binary picks another build of it, e.g. build/native/sitl_wrap (device time and
    telemetry sequence start 5000 ticks before their 2^32 wrap). plant is a RigParams for
    the simulated rig (default sim/params.toml), e.g. from plantfile.load; plant_params a
    flat file already written; external a plant server."""

    READY = "SITL ready"  # the line a started port prints once its loop runs

    def __init__(self, *args: str, plant_params: str | None = None, external: str | None = None,
                 binary: str | os.PathLike = SITL, plant=None):
        self._tmp = tempfile.TemporaryDirectory()
        cmd = [str(binary), *args]
        if external:
            cmd += ["--external-plant", external]
        else:
            if plant_params is None:
                plant_params = os.path.join(self._tmp.name, "plant.txt")
                write_plant_params(plant_params, plant)
            cmd += ["--plant-params", plant_params]
        self._start(cmd)

    def _start(self, cmd: list[str], env: dict | None = None) -> None:
        """Run a port's process and read its endpoints up to the READY line.

        It runs in a session of its own, so a terminal's Ctrl-C reaches only the host,
        which then stops the device in order before it stops this process."""
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, env=env, start_new_session=True)
        try:
            self._read_endpoints()
        except BaseException:  # a stop signal or a failed start: the port must not live on
            self.proc.terminate()  # SIGTERM: a port zeroes its output on the way out
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            raise
        self.clients: list[Client] = []

    def _read_endpoints(self) -> None:
        self.uart = self.can = None
        self.scheduling: str | None = None  # the SCHED_FIFO report of --sched-fifo
        for line in self.proc.stdout:
            words = line.split()
            if line.startswith("UART pty"):
                self.uart = words[2]
            elif line.startswith("UART tcp"):
                self.uart = "socket://" + words[2]
            elif line.startswith("UART unix"):
                self.uart = UNIX_PREFIX + words[2]
            elif line.startswith("CAN slcan pty"):
                self.can = words[3]
            elif line.startswith(("SCHED_FIFO", "mlockall")):
                self.scheduling = line.strip()
            elif line.startswith(self.READY):
                break
        else:
            self._failed_to_start()

    def _failed_to_start(self) -> None:
        self.proc.wait(timeout=10)
        why = (self.proc.stderr.read().strip().splitlines() or ["no message"])[0]
        raise NoDeviceError(f"the SITL did not start ({why})")

    def client(self, connect: bool = True) -> Client:
        c = Client(open_port(self.uart))
        self.clients.append(c)
        if connect:
            c.connect()
        return c

    def wait(self, timeout: float = 30.0) -> int:
        return self.proc.wait(timeout=timeout)

    def stop(self) -> str:
        """Terminate (SIGTERM, files are closed cleanly) and return stderr."""
        for c in self.clients:
            c.close()
            c.port.close()
        if self.proc.poll() is None:
            self.proc.terminate()
        _, err = self.proc.communicate(timeout=10)
        self._tmp.cleanup()
        return err

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


class SimLink(SerialLink):
    """Starts the native SITL (realtime, UART and CAN ptys) and talks to it over its UART pty."""

    kind = "sim"

    def __init__(self, *sitl_args: str, plant_file: str | None = None):
        if not SITL.exists():
            raise NoDeviceError(f"{SITL} is missing: run `make` first")
        plant = None
        if plant_file is not None:
            from smactl.sim import plantfile

            plant = plantfile.load(plant_file)  # checked before the SITL starts
        self.sitl = Sitl("--realtime", "--stop-with-parent", *sitl_args, plant=plant)
        super().__init__(self.sitl.uart)
        self.address = "sim"  # errors name what the user typed, not the internal pty

    def close(self) -> None:
        super().close()
        self.sitl.stop()


def serve_external_plant(listener: socket.socket, plant) -> int:
    """Accept one SITL and run it in lockstep: plant(dac_code) -> adc_code once per tick.

    Returns the number of ticks served when the SITL closes the connection.
    """
    return serve_lockstep(listener, lambda _tick, dac: plant(dac))


def serve_lockstep(listener: socket.socket, answer) -> int:
    """Accept one SITL; answer(tick, dac_code) -> adc_code once per tick, until it closes.

    Returns the number of ticks served.
    """
    conn, _ = listener.accept()
    with conn:
        if conn.family == socket.AF_INET:
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        f = conn.makefile("rwb", buffering=0)
        if _read_exact(f, 8) != HELLO:
            raise ConnectionError("not an smactl SITL (bad hello)")
        f.write(HELLO)
        ticks = 0
        try:
            while (m := _read_exact(f, 8)) is not None:
                tick, dac, _flags = struct.unpack("<IHH", m)
                f.write(struct.pack("<IHH", tick, int(answer(tick, dac)) & 0xFFFF, 0))
                ticks += 1
        except (ConnectionResetError, BrokenPipeError):
            pass  # the SITL was stopped mid-tick: the session ends like at end-of-file
        return ticks


def _read_exact(f, n: int) -> bytes | None:
    buf = b""
    while len(buf) < n:
        chunk = f.read(n - len(buf))
        if not chunk:
            return None
        buf += chunk
    return buf
