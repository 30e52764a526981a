"""`experiment paper --via sitl`: the paper's runs through the firmware app, protocol and pty.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

The SITL runs in lockstep with the simulated rig served from this process over its
external-plant socket (docs/external-plant.md), so the host sets the plant's start exactly
as closed_loop.run does: at rest on the heating branch at the trajectory's start, the
converter already at the holding current, the noise generator freshly seeded. The host
configures the firmware's parameters from the same gains, queues [hold the start for the
settling time, then the trajectory's moves], and releases the plant on the tick the `run`
command executes. Everything the firmware sees arrives as telemetry over the pty.

Both start the law as the firmware's run command does and convert codes with the
firmware's own io.h, so the results are identical to closed_loop.run's
(tests/test_e2e_via_sitl.py).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import queue
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Mapping

import numpy as np

from smactl._native._smaplant import ffi, lib
from smactl.device.api import load_profile
from smactl.link.client import Client, LinkError
from smactl.sim import closed_loop
from smactl.sim.gains import PidGains, from_mapping
from smactl.sim.plant import RigParams, lpf_alpha
from smactl.sim.sitl import Sitl, serve_lockstep
from smactl.wire import codec as p
from smactl.wire.ffwd import Profile

SIGNALS = ("theta_d", "theta_raw", "u", "state", "fault")
BACKLOG_TICKS = 200  # the plant runs at most this far ahead of the telemetry received
STALL_S = 10.0  # no telemetry for this long while the run is due: the port or its plant stopped
COMPARED = ("theta_ref", "theta_meas", "u", "theta_true")  # every tick, against in-process


def _lockstep_sitl(plant_address: str) -> Sitl:
    """The native SITL in lockstep with the plant at plant_address."""
    return Sitl("--lockstep", external=plant_address)


def firmware_params(law: str, gains: Mapping[str, float], params: RigParams) -> dict:
    """The firmware parameters that configure `law` like closed_loop.run(law, gains)."""
    g = from_mapping(law, {**closed_loop.DEFAULT_GAINS[law], **gains},
                     params.sensor["lpf_cutoff"], params.rig["vi_max"])
    out = {"law": law, "prefilter_order": g.meas.prefilter_order,
           "prefilter_alpha": lpf_alpha(g.meas.prefilter_hz), "est_delay": g.meas.delay,
           "i_max": g.limit.u_max, "slew_max": g.limit.slew_per_tick,
           # closed_loop has no protection layer: no overrun fault (QEMU's virtual clock runs
           # on while the emulated UART's bytes reach the host) and an i2t budget the paper's
           # runs cannot reach (the watchdog: _quiet_watchdog).
           "overrun_limit": 0, "i2t_limit": 100.0,
           # the cooling preview belongs to the reference, so every law's run sets it
           "ref_preview": float(gains.get("ref_preview", 0.0))}
    if isinstance(g, PidGains):
        out.update(pid_kp=g.kp, pid_ki=g.ki, pid_kd=g.kd,
                   pid_deriv_alpha=lpf_alpha(g.deriv_hz) if g.deriv_hz else 0.0)
        return out
    out.update(mbar=g.mbar, eta_alpha=lpf_alpha(g.eta_hz) if g.eta_hz else 0.0,
               lambda2=g.lambda2)
    if law == "tdesmc":
        out.update(lambda1=g.lambda1, k=g.k, hold_band=g.hold_band, ff_current=g.ff_current,
                   ff_velocity=g.ff_velocity, ff_lead=g.ff_lead, ivf_gain=g.ivf_gain)
    else:
        out["lsmc_lambda"] = g.lambda1
    return out


def _quiet_watchdog(c: Client) -> None:
    """The host is silent during a run. A simulator build switches the link watchdog off
    (lockstep outruns the wall clock); a port that refuses 0 (the S626 bridge) gets the
    longest timeout, which a run must finish within."""
    try:
        c.set("link_timeout_ms", 0)
    except p.DeviceError as e:
        if e.name != "out_of_range":
            raise
        c.set("link_timeout_ms", p.PARAMS["link_timeout_ms"].max)


def paper_moves(trajectory: str) -> list[tuple[int, int, int]]:
    """The preset's moves as (from_q16, to_q16, ticks), from the core's own table."""
    seq = ffi.new("struct traj_seq *")
    lib.traj_seq_paper(seq, p.PAPER_PRESETS[trajectory])
    moves = (seq.moves[i] for i in range(seq.count))
    return [(getattr(m, "from"), getattr(m, "from") + m.delta, m.ticks) for m in moves]


class LockstepPlant:
    """The rig served to the SITL: frozen until released, then one plant tick per SITL tick."""

    def __init__(self, params: RigParams, seed: int, start_deg: float):
        self._plant_params, self._rig_params = params.plant_struct(), params.rig_struct(seed)
        self.plant, self.rig = ffi.new("struct plant *"), ffi.new("struct rig *")
        pp = self._plant_params
        if (lib.plant_init(self.plant, pp) != 0
                or lib.rig_init(self.rig, self._rig_params, pp.substep, pp.substeps_per_tick)):
            raise ValueError("plant or rig parameters out of range")
        hold = lib.plant_set_equilibrium(self.plant, start_deg)
        if hold < 0:
            raise ValueError("the trajectory starts outside the stroke")
        lib.rig_reset(self.rig, hold)
        self._current = ffi.new("double[]", 32)
        self.theta = lib.plant_angle(self.plant)
        self.code = lib.rig_sample(self.rig, self.theta)  # sim/loop.c's first sample
        self.true_angle: dict[int, float] = {}
        self.live_from: int | None = None
        self.run_tick: int | None = None  # set when the run command executed before release
        self.pause, self.release = threading.Event(), threading.Event()
        self.received = 0  # telemetry records the host has (for back-pressure)
        self.progress = threading.Condition()

    def answer(self, tick: int, dac: int) -> int:
        if self.live_from is None:
            if not self.pause.is_set():
                return self.code
            self.release.wait()
            # The run command executes in this tick, or executed in the one before when the
            # port was descheduled between its plant exchange and its serial poll.
            self.live_from = self.run_tick or tick
        if tick > self.live_from:
            lib.rig_drive(self.rig, dac, self._current)
            lib.plant_tick(self.plant, self._current)
            self.theta = lib.plant_angle(self.plant)
            self.code = lib.rig_sample(self.rig, self.theta)
            with self.progress:
                self.progress.wait_for(
                    lambda: self.received >= tick - self.live_from - BACKLOG_TICKS, 1.0)
        self.true_angle[tick] = self.theta
        return self.code

    def serve(self, listener: socket.socket) -> None:
        serve_lockstep(listener, self.answer)


def _send_raw(client: Client, name: str, **args) -> int:
    """Write one command frame without waiting; returns its sequence number."""
    client.seq = (client.seq + 1) & 0xFF
    msg, payload = p.encode_command(name, **args)
    client.port.write(p.encode_frame(client.seq, msg, payload))
    return client.seq


def _await_acks(client: Client, seqs: dict[int, str], timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while seqs:
        try:
            seq, ack = client.acks.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            raise LinkError(f"no ack for {', '.join(seqs.values())}") from None
        if seq in seqs:
            status = p.unpack_fields(p.MESSAGES[p.MSG_ACK]["fields"], ack)["status"]
            name = seqs.pop(seq)
            if status:
                raise p.DeviceError(name, status)


def _early_ack_tick(client: Client, seqs: dict[int, str], name: str) -> int | None:
    """The device tick of the named command's ack if it has arrived already (acks stay
    queued for _await_acks)."""
    arrived = []
    while not client.acks.empty():
        arrived.append(client.acks.get_nowait())
    for item in arrived:
        client.acks.put(item)
    for seq, ack in arrived:
        if seqs.get(seq) == name:
            return p.unpack_fields(p.MESSAGES[p.MSG_ACK]["fields"], ack)["tick"]
    return None


def run(law: str = "tdesmc", gains: Mapping[str, float] | None = None,
        trajectory: str = "high", seed: int = 1,
        settle_s: float = closed_loop.SETTLE_S,
        start: Callable[[str], object] = _lockstep_sitl, ffwd: Profile | None = None) -> dict:
    """One closed loop through a firmware port; the same keys as closed_loop.run where
    defined. start(plant_address) starts the port under test against the plant served
    there (a context manager with .client()): the SITL by default, the S626 bridge over
    its double (smactl.s626.over_plant), the emulated STM32F405 (via_qemu). ffwd plays
    as closed_loop.run plays it: loaded with the settling move's ticks as its hold, so
    that its tick 0 is the trajectory's."""
    params = RigParams.from_file()
    moves = paper_moves(trajectory)
    settle = round(settle_s * 1000)
    n = sum(m[2] for m in moves)
    plant = LockstepPlant(params, seed, moves[0][0] / 65536)
    records: list[p.Telemetry] = []

    def on_record(t: p.Telemetry) -> None:
        records.append(t)
        with plant.progress:
            plant.received += 1
            plant.progress.notify()

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "plant.sock")
        listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        listener.bind(path)
        listener.listen(1)
        server = threading.Thread(target=plant.serve, args=(listener,), daemon=True)
        server.start()
        with start(f"unix:{path}") as device:
            c = device.client()
            for name, value in firmware_params(law, gains or {}, params).items():
                c.set(name, value)
            _quiet_watchdog(c)
            c.set("mode", "traj")
            c.command("traj_clear")
            c.command("hold", angle=moves[0][0])  # where the first queued move starts
            c.command("traj_append", to=moves[0][0], ticks=settle)
            for _, to, ticks in moves:
                c.command("traj_append", to=to, ticks=ticks)
            if ffwd is not None:
                load_profile(c, ffwd, hold_ticks=settle)
                c.set("ffwd", "on")
            c.command("arm")
            c.on_telemetry = on_record
            plant.pause.set()
            time.sleep(0.05)  # the SITL now waits for the plant in its next tick
            signals = p.PARAMS["telem_signals"].set_args(p.signal_mask(SIGNALS))
            seqs = {_send_raw(c, "param_set", **signals): "telemetry on",
                    _send_raw(c, "param_set", **p.PARAMS["telem_decimation"].set_args(1)):
                        "decimation",
                    _send_raw(c, "run"): "run"}
            time.sleep(0.05)  # let the pty deliver the frames before the tick proceeds
            if not getattr(device, "POLLS_WHILE_TICK_WAITS", False):
                plant.run_tick = _early_ack_tick(c, seqs, "run")
            plant.release.set()
            _await_acks(c, seqs)
            plant_tick_end = None
            seen, seen_at = 0, time.monotonic()
            while True:
                if plant.live_from is not None:
                    plant_tick_end = plant.live_from + settle + n - 1
                    if records and records[-1].tick >= plant_tick_end:
                        break
                if len(records) != seen:
                    seen, seen_at = len(records), time.monotonic()
                elif time.monotonic() - seen_at > STALL_S:
                    raise TimeoutError(f"no telemetry for {STALL_S:.0f} s after "
                                       f"{len(records)} ticks: the port or its plant "
                                       "stopped answering")
                time.sleep(0.01)
            last = records[-1]
        listener.close()

    first = plant.live_from + settle
    by_tick = {t.tick: t for t in records if first <= t.tick <= plant_tick_end}
    if len(by_tick) != n:
        raise RuntimeError(f"telemetry lost: {n - len(by_tick)} of {n} ticks missing")
    window = [by_tick[first + k] for k in range(n)]
    if any(t.values["fault"] for t in window):
        raise RuntimeError("the device faulted: " + ", ".join(p.fault_names(last.raw["fault"])))
    out = {"theta_ref": np.array([t.values["theta_d"] for t in window]),
           "theta_meas": np.array([t.values["theta_raw"] for t in window]),
           "theta_true": np.array([plant.true_angle[first + k] for k in range(n)]),
           "u": np.array([t.values["u"] for t in window]),
           "t": np.arange(n) / 1000.0, "telemetry_dropped": last.dropped}
    out.update(closed_loop.error_stats(out))
    return out


def run_paper(args: argparse.Namespace, via: str = "sitl",
              start: Callable[[str], object] = _lockstep_sitl) -> int:
    """Print RMS and max errors through a port beside the in-process loop's, and whether
    every tick is identical; with --out, write DIR/results.json."""
    laws = {"pid": closed_loop.PAPER_PID, "tdesmc": closed_loop.PAPER_TDESMC}
    print(f"{'law':8}{'speed':6}{'rms ' + via:>12}{'rms in-proc':>13}{'max ' + via:>12}"
          f"{'max in-proc':>13}  identical")
    results: dict = {"via": via, "trajectories": {}}
    all_same = True
    for law, gains in laws.items():
        for speed in args.speeds:
            wire = run(law, gains, speed, seed=args.seed, start=start)
            ref = closed_loop.run(law, gains, speed, seed=args.seed)
            same = all(np.array_equal(wire[k], ref[k]) for k in COMPARED)
            all_same &= same
            results["trajectories"].setdefault(speed, {})[law] = {
                "rms_deg": wire["rms"], "max_deg": wire["max"], "identical_to_in_process": same}
            print(f"{law:8}{speed:6}{wire['rms']:12.6f}{ref['rms']:13.6f}"
                  f"{wire['max']:12.6f}{ref['max']:13.6f}  {'yes' if same else 'NO'}",
                  flush=True)
    if args.out:
        out = pathlib.Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {out / 'results.json'}")
    if not all_same:
        print(f"error: a run through {via} differs from the in-process run", file=sys.stderr)
    return 0 if all_same else 1
