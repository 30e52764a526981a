"""A device command's session: connect, defer stop signals, log, put back, stop safely.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

The CLI's device commands and the device programmes (characterize, tune on a device) share
these steps. Signals: SIGINT, SIGTERM and SIGHUP never interrupt code run by run_deferred.
The handler only records the signal and cancels the open device (api.Device.cancel), so
the wait in progress ends at its next heartbeat and the shutdown path (stop, disarm, end
telemetry, close the log) runs to its end however many signals follow. Then the command
exits 128 + the first signal's number (docs/cli.md).
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import time

from smactl.device import api
from smactl.device.signals import STOP_SIGNALS
from smactl.wire import codec as p

# mode tells which reference produced theta_d (e.g. a stream that ran dry holds its last).
# ffwd, the feed-forward profile's current (0 without one), is the device's last bit:
# its column comes after the others, so readers by position keep theirs.
LOG_SIGNALS = ("theta_d", "theta", "theta_raw", "e", "u", "state", "mode", "fault", "ffwd")
END_WAIT_S = 1.0  # longest wait for the record of the last command's tick
# What a command changes for its own duration and puts back (restoring).
TELEMETRY_PARAMS = ("telem_signals", "telem_decimation", "can_telem_ms")
SESSION_PARAMS = ("mode", *TELEMETRY_PARAMS)
signals_received: list[int] = []  # the stop signals received, first first
_devices: list[api.Device] = []  # the open device, cancelled by a signal


def _on_signal(signum, frame) -> None:
    signals_received.append(signum)
    for dev in _devices:
        dev.cancel(f"stopped by {signal.Signals(signum).name}")


def defer_signals() -> None:
    """From now on a stop signal is recorded and cancels the open device (the module's
    docstring) instead of interrupting."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, _on_signal)


def run_deferred(command, args: argparse.Namespace, defer: bool = True) -> int:
    """command(args) with stop signals deferred (the module's docstring); 128 + N after
    stop signal N. Every device command runs so: the CLI's (commands.dispatch),
    characterize and tune on a device."""
    if defer:
        defer_signals()
    try:
        code = command(args)
    except api.CancelledError:
        code = 0  # reported below: the signal decides the exit code
    finally:
        for sig in STOP_SIGNALS:  # done: more signals must not change the exit code now
            signal.signal(sig, signal.SIG_IGN)
    if signals_received:
        print(f"smactl: stopped by {signal.Signals(signals_received[0]).name}", file=sys.stderr)
        return 128 + signals_received[0]
    return code


def connect(args: argparse.Namespace) -> api.Device:
    """The device, identified; a stop signal meanwhile ends the handshake at its next
    exchange (nothing has moved)."""
    if not args.device:
        raise api.NoDeviceError("no device: pass -d sim, a serial path or URL, or can:IF:CH")
    dev = api.connect(args.device, bitrate=args.bitrate, identify=False)
    _devices.append(dev)  # cancelled by a signal from here on
    if signals_received:
        dev.cancel("stopped by " + signal.Signals(signals_received[0]).name)
    return api.identified(dev)


@contextlib.contextmanager
def restoring(dev: api.Device, names: tuple[str, ...]):
    """Put back, on every path, each of the parameters names that this command changed,
    unless another client has changed it since (then it is that client's)."""
    before = {name: dev.params.get(name) for name in names}
    try:
        yield
    finally:
        try:
            for name, value in before.items():
                if name not in dev.written:
                    continue
                q = p.PARAMS[name]
                now = dev.params.get(name)
                if q.to_raw(now) == q.to_raw(dev.written[name]) != q.to_raw(value):
                    dev.params.set(name, value)
        except (api.SmactlError, api.LinkError, api.DeviceError):
            pass  # a vanished device: nothing to put back


def format_value(value) -> str:
    """A parameter value as the CLI prints it: floats to 6 significant digits."""
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _state(dev: api.Device) -> str:
    try:
        return dev.status()["state"]
    except (api.SmactlError, api.LinkError, api.DeviceError):
        return "unknown"


def safe_stop(dev: api.Device) -> str:
    """Current off and disarmed on the way out (no watchdog fault after we leave); the
    state the device is left in.

    Stop and disarm are each tried even if the one before failed."""
    state = _state(dev)
    for step, states in ((dev.stop, ("running", "unknown")),
                         (dev.disarm, ("running", "armed", "unknown"))):
        if state in states:
            # e.g. bad_state after a fault, or a vanished device
            with contextlib.suppress(api.SmactlError, api.LinkError, api.DeviceError):
                step()
    return _state(dev)


def check_log_format(path: str | None, fmt: str | None = None) -> None:
    """Refuse a log format that cannot be written before a device is opened or moved."""
    if path:
        from smactl.wire import logio

        logio.log_format(path, fmt)


def start_logging(dev: api.Device, path: str, fmt: str | None = None):
    """A log writer at path subscribed to dev's LOG_SIGNALS, every tick; end_logging
    ends it."""
    from smactl.wire import logio

    writer = logio.open_writer(path, fmt)
    # The device counts drops since it started: the log counts this session's.
    writer.dropped_base = dev.stats().device.get("telem_dropped", 0)
    dev.subscribe(writer)
    dev.start_telemetry(LOG_SIGNALS, 1)  # over CAN the device's fixed frames
    return writer


def end_logging(dev: api.Device, writer) -> None:
    """Wait for the record of the last command's tick, unsubscribe, end telemetry and
    close the log; a vanished device ends it with what arrived."""
    try:
        # Over serial the record of the tick that ran the last command (e.g. disarm) is
        # sent after its ack: wait for it so the log ends in the state that command left.
        tick = dev.status()["tick"] if dev.transport != "can" else None
        deadline = time.monotonic() + END_WAIT_S
        while (tick is not None and writer.error is None and time.monotonic() < deadline
               and (writer.last_tick < 0 or api.ticks_until(writer.last_tick, tick) > 0)):
            time.sleep(0.002)
    except (api.SmactlError, api.LinkError):
        pass  # the device vanished: log what arrived
    dev.unsubscribe(writer)
    # A vanished device: the log is complete anyway.
    with contextlib.suppress(api.SmactlError, api.LinkError, api.DeviceError):
        dev.stop_telemetry()
    writer.close()  # OSError (e.g. a full disk) now that the device is safe

def assignments(words: list[str]) -> list[tuple[str, float | str]]:
    """NAME=VALUE words, or NAME VALUE pairs; values parse by the parameter's type."""
    pairs = [w.split("=", 1) for w in words] if all("=" in w for w in words) else \
        [words[i:i + 2] for i in range(0, len(words), 2)]
    out = []
    for pair in pairs:
        if len(pair) != 2:
            raise api.UsageError("params set: want NAME=VALUE ... (or NAME VALUE ...)")
        name, text = pair
        out.append((name, api.parse_value(api.param_named(name), text)))
    return out
