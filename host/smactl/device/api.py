"""The public library API: connect(device) -> Device, with parameters, motion and telemetry.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

docs/cli.md shows it in use; its examples are executed by tests/test_host_api.py.
smactl.api is this module's stable public name.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import queue
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from itertools import islice
from typing import Self

from smactl.device.links import open_link
from smactl.link.client import LinkError
from smactl.link.transport import LinkStats
from smactl.wire import codec as p
from smactl.wire import strict
from smactl.wire.codec import DeviceError, MismatchError, Telemetry
from smactl.wire.errors import (
    BadInputError,
    DeviceVanishedError,
    MissingPackageError,
    NoDeviceError,
    PortBusyError,
    SmactlError,
    UnsupportedError,
    UsageError,
)
from smactl.wire.ffwd import Profile

PRESET_START_DEG = 20.0  # the paper's Fig. 5 trajectories start (and end) here
ALL_SIGNALS = tuple(p.SIGNALS)
HEARTBEAT_S = 0.05  # a tenth of the default link_timeout_ms
STREAM_LEAD_TICKS = 100  # first streamed setpoint this far in the future: room for the link
MOVE_MAX_S = 3600  # the longest move traj_append accepts (firmware/app/reference.c)
TICK_MASK = 0xFFFFFFFF  # device ticks are u32 and wrap after 49.7 days


def tick_add(tick: int, n: int) -> int:
    """The device tick n ticks after tick, across the wrap."""
    return (tick + n) & TICK_MASK


def ticks_until(now: int, target: int) -> int:
    """Ticks from now to target (negative once target has passed), across the wrap."""
    d = (target - now) & TICK_MASK
    return d - (1 << 32) if d >= 1 << 31 else d


class DeviceFaultError(SmactlError):
    """The device latched a fault (the fault word names it)."""

    exit_code = 8

    def __init__(self, fault: int):
        self.fault = fault
        super().__init__("device fault: " + (", ".join(p.fault_names(fault)) or hex(fault)))


class ParamValueError(DeviceError):
    """A parameter value refused on the host by the dictionary's rules; nothing was written."""

    def __init__(self, what: str, error: str, rule: str):
        RuntimeError.__init__(self, f"{what}: {error} ({rule})")
        self.command, self.code, self.name = "param_set", p.ERRORS.index(error), error


class OutOfStrokeError(DeviceError):
    """A setpoint outside [stroke_min, stroke_max]; refused before anything moved."""

    def __init__(self, angle: float, low: float, high: float):
        RuntimeError.__init__(self, f"setpoint {angle:.15g} deg is outside the stroke "
                                    f"[{low:g}, {high:g}] deg (stroke_min, stroke_max)")
        self.command, self.code = "setpoint", p.ERRORS.index("out_of_stroke")
        self.name = "out_of_stroke"


class CancelledError(SmactlError):
    """Device.cancel() was called (the CLI does on SIGINT, SIGTERM and SIGHUP); the wait in
    progress ended at its next heartbeat. Nothing was left half-done on the device."""

    exit_code = 130


class SubscriberError(SmactlError):
    """A telemetry subscriber failed (e.g. its log file could not be written)."""


class OverriddenError(SmactlError):
    """Another client changed the device's state, mode or law while this host watched
    it (Device.watch); the caller then stops it, as after any error."""

    exit_code = 10


WATCHED = ("state", "mode", "law")  # what Device.watch compares at every status check


class ProfileLawError(SmactlError):
    """A feed-forward profile learned for another law than the device runs; refused
    before anything was written."""

    exit_code = 10


def _allowed(q: p.Param) -> str:
    return "|".join(q.values) if q.type == "enum" else f"[{q.min:g}, {q.max:g}] {q.unit}".rstrip()


def check_value(q: p.Param, value) -> float | int | str:
    """value if the dictionary allows it for q (type, finiteness, whole number, range,
    resolution), else ParamValueError naming the parameter and the rule."""
    shown = f"{value:g}" if isinstance(value, float) else repr(value)
    what = f"{q.name} = {shown}"
    if q.type == "enum":
        if isinstance(value, str) and value in q.values:
            return value
        if isinstance(value, str):
            raise ParamValueError(what, "out_of_range", f"want one of {_allowed(q)}")
        raise ParamValueError(what, "wrong_type", f"want one of {_allowed(q)} (a name)")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParamValueError(what, "wrong_type", f"want a number in {_allowed(q)}")
    if not math.isfinite(value):
        raise ParamValueError(what, "out_of_range", f"want a finite number in {_allowed(q)}")
    if q.type in ("u8", "i32"):
        if value != int(value):
            raise ParamValueError(what, "wrong_type", f"want a whole number in {_allowed(q)}")
        value = int(value)
    if not q.min <= value <= q.max:
        raise ParamValueError(what, "out_of_range", f"outside {_allowed(q)}")
    if value != 0 and q.to_raw(value) == 0:
        raise ParamValueError(what, "out_of_range", f"below the resolution of {q.type} "
                                                    f"(1/{p.PARAM_SCALE[q.type]}); want 0 or "
                                                    f"a larger value")
    return value


def parse_value(q: p.Param, text: str) -> float | int | str:
    """A value of q from text (the command line), checked by check_value."""
    if q.type == "enum":
        return check_value(q, text)
    try:
        if not strict.is_number(text):
            raise InvalidOperation
        exact = Decimal(text)
    except InvalidOperation:
        raise ParamValueError(f"{q.name} = {text!r}", "wrong_type",
                              f"want a number in {_allowed(q)}") from None
    value = float(exact) if exact.is_finite() else math.nan
    if exact.is_finite() and exact != 0 and value == 0:  # underflow, e.g. 1e-400
        raise ParamValueError(f"{q.name} = {text}", "out_of_range",
                              f"below the resolution of {q.type}; want 0 or a larger value")
    if not math.isfinite(value):
        raise ParamValueError(f"{q.name} = {text}", "out_of_range",
                              f"want a finite number in {_allowed(q)}")
    return check_value(q, value)


@dataclass(frozen=True)
class ParamValue:
    """One parameter's value next to its schema entry."""

    param: p.Param
    value: float | int | str

    def row(self) -> dict:
        q = self.param
        rng = list(q.values) if q.type == "enum" else [q.min, q.max]
        return {"name": q.name, "value": self.value, "unit": q.unit, "range": rng,
                "runtime": q.runtime, "doc": q.doc}


class Params:
    """The device's parameters by name, in engineering units; the device validates writes."""

    def __init__(self, link, on_write: Callable[[str, object], None] | None = None):
        self._link = link
        self._on_write = on_write  # told of every value written

    def get(self, name: str) -> float | int | str:
        """Read one parameter (KeyError for an unknown name)."""
        return self._link.get(param_named(name).name)

    def set(self, name: str, value: float | str) -> None:
        """Write one parameter; DeviceError (e.g. out_of_range) leaves the old value.

        The value is checked against the dictionary first (ParamValueError), then on the
        device, whose own limits may be narrower (a board refuses link_timeout_ms = 0)."""
        q = param_named(name)
        value = check_value(q, value)
        try:
            self._link.set(q.name, value)
        except DeviceError as exc:
            raise DeviceError(f"{name} = {value} refused by the device", exc.code) from None
        if self._on_write is not None:
            self._on_write(q.name, value)

    def write(self, values: dict) -> list[str]:
        """Write several parameters all or nothing; returns the names that changed.

        Every value is checked before the first write, and the new set against the rules
        between parameters (the device's, from the schema: ParamValueError inconsistent).
        The writes go in an order that keeps every rule after each (to move the stroke up,
        stroke_max first). If the device refuses one anyway (e.g. not_while_running), the
        ones already written are restored."""
        checked = {param_named(name).name: check_value(param_named(name), v)
                   for name, v in values.items()}
        related = {n for rule in p.RULES if set(p.rule_params(rule)) & checked.keys()
                   for n in p.rule_params(rule)}
        old = {name: self.get(name) for name in checked.keys() | related}
        for rule in p.broken_rules({**old, **checked}):
            shown = ", ".join(f"{n} = {checked.get(n, old[n]):g}" for n in p.rule_params(rule))
            raise ParamValueError(shown, "inconsistent", f"want {p.rule_text(rule)}")
        written: list[str] = []
        try:
            for name in _rule_keeping_order(old, checked):
                self.set(name, checked[name])
                written.append(name)
        except DeviceError:
            for name in reversed(written):
                self.set(name, old[name])
            raise
        return written

    def list(self) -> list[ParamValue]:
        """Every parameter with its current value."""
        return [ParamValue(q, self._link.get(q.name)) for q in p.PARAMS.values()]

    def save(self) -> None:
        """Store the current set in non-volatile memory."""
        self._link.command("param_save")

    def load(self) -> None:
        """Restore the stored set."""
        self._link.command("param_load")

    def reset(self) -> None:
        """Reset every parameter to its default (not while RUNNING)."""
        self._link.command("param_defaults")

    def export(self, path: str | os.PathLike | None = None) -> dict:
        """All values as {name: value}; also written as JSON to path if given, whole or
        not at all (write_file_atomic)."""
        values = {v.param.name: v.value for v in self.list()}
        if path is not None:
            write_file_atomic(path, json.dumps(values, indent=2) + "\n")
        return values

    def import_(self, source: str | os.PathLike | dict) -> list[str]:
        """Write the values of a dict or JSON file all or nothing (see write()); returns
        the names that changed. BadInputError for a file that is not a JSON object."""
        if not isinstance(source, dict):
            with open(source) as f:
                source = load_json_object(f, str(source))
        return self.write(source)


def load_json_object(f, name: str) -> dict:
    """The JSON object in the open file f (named name in errors); duplicate keys refused."""
    try:
        values = strict.json_loads(f.read())
    except (ValueError, UnicodeDecodeError) as exc:
        raise BadInputError(f"{name}: not JSON ({exc})") from None
    if not isinstance(values, dict):
        raise BadInputError(f"{name}: want a JSON object of name: value")
    return values


def write_file_atomic(path: str | os.PathLike, text: str) -> None:
    """text as the file path: a regular file (or a new one) is written beside it and
    renamed over it once complete, so a full disk leaves the old file as it was; a
    device or pipe (/dev/stdout) is written directly. OSError names the file."""
    path = os.fspath(path)
    tmp = None
    try:
        if os.path.exists(path) and not os.path.isfile(path):
            with open(path, "w") as f:
                f.write(text)
            return
        fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.",
                                   dir=os.path.dirname(path) or ".")
        with os.fdopen(fd, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise OSError(f"{path}: cannot write ({exc.strerror or exc})") from None


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_moves(moves: Sequence[tuple[float, float]]) -> None:
    """BadInputError unless moves is 1 to traj_queue (to_deg, seconds) pairs, finite, with
    0 <= seconds <= the device's longest move."""
    most = p.SCHEMA["protocol"]["traj_queue"]
    if not 1 <= len(moves) <= most:
        raise BadInputError(f"a trajectory has 1 to {most} moves, not {len(moves)}")
    for k, (to, seconds) in enumerate(moves, 1):
        if not (math.isfinite(to) and math.isfinite(seconds)):
            raise BadInputError(f"move {k}: to_deg and seconds must be finite numbers")
        if not 0 <= seconds <= MOVE_MAX_S:
            raise BadInputError(f"move {k}: seconds {seconds:g} outside [0, {MOVE_MAX_S}]")


def _check_profile(profile, allow_none: bool = True) -> None:
    """TypeError unless profile is a feed-forward Profile (or None where allowed)."""
    if not (isinstance(profile, Profile) or (allow_none and profile is None)):
        raise TypeError(f"ffwd must be a smactl.wire.ffwd.Profile, not {type(profile).__name__}")


def load_profile(link, profile: Profile, hold_ticks: int = 0) -> None:
    """Load profile into the device on link (a Client or a Device's link): ffwd_clear
    with its knot spacing and hold_ticks (the reference's ticks before its tick 0, which
    hold its first knot), then ffwd_append in chunks of the schema's ffwd_chunk.
    TypeError for anything but a Profile, before anything is sent; DeviceError
    not_while_running while a profile plays (ffwd on in a run), queue_full for one the
    device cannot hold."""
    _check_profile(profile, allow_none=False)
    capacity = link.command("ffwd_clear", knot_ticks=profile.knot_ticks,
                            hold_ticks=hold_ticks)["capacity"]
    if profile.knots.size > capacity:
        raise DeviceError(f"a profile of {profile.knots.size} knots (the device holds "
                          f"{capacity})", p.ERRORS.index("queue_full"))
    chunk = p.SCHEMA["protocol"]["ffwd_chunk"]
    knots = profile.knots.tolist()
    for offset in range(0, len(knots), chunk):
        link.command("ffwd_append", offset=offset, knots=knots[offset:offset + chunk])


def _rule_keeping_order(old: dict, new: dict) -> list[str]:
    """The names whose values change, in an order in which every set on the way from old
    to new keeps the rules (for less and nonzero rules one always exists when both ends
    keep them); in the given order where any would do."""
    now, pending, order = dict(old), [n for n in new if old[n] != new[n]], []
    while pending:
        name = next((n for n in pending if not p.broken_rules({**now, n: new[n]})), pending[0])
        now[name] = new[name]
        pending.remove(name)
        order.append(name)
    return order


def param_named(name: str) -> p.Param:
    """The parameter of that name; DeviceError unknown_param, as the device answers, if
    there is none."""
    try:
        return p.PARAMS[name]
    except KeyError:
        raise DeviceError(f"parameter {name!r}", p.ERRORS.index("unknown_param")) from None


class Subscription:
    """A telemetry iterator fed by the link's reader thread; close() (or `with`) ends it.

    overflow counts the records dropped because the queue was full."""

    def __init__(self, device: Device, maxsize: int = 100000):
        self._device = device
        self.queue: queue.Queue[Telemetry] = queue.Queue(maxsize)
        self.overflow = 0

    def put(self, t: Telemetry) -> None:
        try:
            self.queue.put_nowait(t)
        except queue.Full:
            self.overflow += 1

    def get(self, timeout: float | None = None) -> Telemetry | None:
        """The next record, or None after timeout seconds."""
        try:
            return self.queue.get(timeout=timeout)
        except queue.Empty:
            return None

    def __iter__(self) -> Iterator[Telemetry]:
        while (t := self.get(timeout=1.0)) is not None or self._device.is_open:
            if t is not None:
                yield t

    def close(self) -> None:
        self._device.unsubscribe(self.put)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class RunResult:
    """Where a trajectory played in device ticks: [start_tick, start_tick + ticks)."""

    start_tick: int
    ticks: int


class Device:
    """One connected controller; use connect() to make one, close() or `with` to end it."""

    def __init__(self, link):
        self.link = link
        self.params = Params(link, on_write=self._note_write)
        self.info: dict = {}
        self.is_open = True
        self._callbacks: list[Callable[[Telemetry], None]] = []
        self._lock = threading.Lock()
        self.subscriber_error: SubscriberError | None = None  # the first failed subscriber
        self.cancelled: str | None = None  # why cancel() was called
        self.written: dict[str, float | int | str] = {}  # the last value this host wrote
        self._watched: dict | None = None  # what this host left the device in (watch())
        link.on_telemetry = self._dispatch

    @property
    def transport(self) -> str:
        return self.link.kind

    def identify(self) -> dict:
        """Handshake: versions and schema check (MismatchError on drift). cancel() ends
        it before its next exchange (CancelledError)."""
        self.info = self.link.identify(check=self._raise_if_cancelled)
        return self.info

    def _raise_if_cancelled(self) -> None:
        if self.cancelled is not None:
            raise CancelledError(self.cancelled)

    # --- state --------------------------------------------------------------------------
    def _action(self, name: str, state: str) -> int:
        tick = self.link.action(name)
        self._expect(state=state)
        return tick

    def arm(self) -> None:
        """DISARMED -> ARMED (the link watchdog starts: keep talking, see keepalive())."""
        self._action("arm", "armed")

    def disarm(self) -> None:
        self._action("disarm", "disarmed")

    def start(self) -> int:
        """ARMED -> RUNNING; returns the device tick."""
        return self._action("run", "running")

    def stop(self) -> None:
        """RUNNING -> ARMED (current off)."""
        self._action("stop", "armed")

    def restart(self) -> int:
        """RUNNING: the law starts afresh (no current, no integral) at the measured angle
        between two device ticks, as stop() then start() with no tick at 0 A between them;
        returns the device tick. Serial link only."""
        return self._action("restart", "running")

    def estop(self) -> None:
        self._action("estop", "fault")

    def clear_faults(self) -> None:
        self._action("clear_faults", "disarmed")

    # --- one controlling host -----------------------------------------------------------
    def watch(self) -> None:
        """From now on every status check (keepalive(), and the waits of hold(), run() and
        stream()) also reads the device's mode and law and compares them and its state
        with what this host last set: OverriddenError when another client changed one.
        unwatch() ends it."""
        st = self.status()
        self._watched = {"state": st["state"], "mode": self.params.get("mode"),
                         "law": self.params.get("law")}

    def unwatch(self) -> None:
        self._watched = None

    def _expect(self, **values) -> None:
        """This host has changed the watched values itself."""
        if self._watched is not None:
            self._watched.update(values)

    def _note_write(self, name: str, value) -> None:
        self.written[name] = value
        if name in WATCHED:
            self._expect(**{name: value})

    def check_watched(self, st: dict) -> None:
        """OverriddenError if, while watched, the device is not in the state (of the
        status st), mode and law this host left it in."""
        if self._watched is None:
            return
        now = {"state": st["state"], "mode": self.params.get("mode"),
               "law": self.params.get("law")}
        changed = [f"{k} {self._watched[k]} -> {now[k]}" for k in WATCHED
                   if now[k] != self._watched[k]]
        if changed:
            self._watched = None  # reported once; the caller stops the device
            raise OverriddenError("another client changed the device: " + ", ".join(changed))

    def status(self) -> dict:
        """{'state': name, 'faults': [names], 'tick': device tick}; also feeds the watchdog."""
        hb = self.link.heartbeat()
        return {"state": p.STATES[hb["state"]], "faults": p.fault_names(hb["fault"]),
                "fault": hb["fault"], "tick": hb["tick"]}

    def keepalive(self, seconds: float, until: Callable[[dict], bool] | None = None) -> dict:
        """Heartbeat for up to seconds (or until until(status)); DeviceFaultError on a fault."""
        deadline = time.monotonic() + seconds
        while True:
            st = self._checked_status()
            if (until and until(st)) or time.monotonic() >= deadline:
                return st
            time.sleep(min(HEARTBEAT_S, max(0.0, deadline - time.monotonic())))

    def _checked_status(self) -> dict:
        st = self.status()
        if st["fault"]:
            raise DeviceFaultError(st["fault"])
        self.check_watched(st)
        if self.subscriber_error is not None:
            raise self.subscriber_error
        self._raise_if_cancelled()
        return st

    def cancel(self, reason: str = "cancelled") -> None:
        """End the wait in progress (keepalive, hold, run, stream) at its next heartbeat
        with CancelledError; safe from a signal handler or another thread. The caller then
        stops and disarms as it would after any error."""
        self.cancelled = reason

    def check_stroke(self, low: float, high: float) -> None:
        """OutOfStrokeError unless setpoints from low to high [deg] lie in the stroke
        (the device checks too; this refuses before anything moves)."""
        for angle in (low, high):
            if not math.isfinite(angle):
                raise BadInputError(f"setpoint {angle} deg is not a finite number")
        smin, smax = self.params.get("stroke_min"), self.params.get("stroke_max")
        for angle in (low, high):
            if not p.to_q16(smin) <= p.to_q16(angle) <= p.to_q16(smax):
                raise OutOfStrokeError(angle, smin, smax)

    def _ensure_running(self, settle_s: float) -> None:
        st = self._checked_status()
        if st["state"] == "disarmed":
            self.arm()
            st["state"] = "armed"
        if st["state"] == "armed":
            self.start()
        self.keepalive(settle_s)

    def hold(self, angle: float, settle_s: float = 0.0) -> None:
        """Mode hold at angle [deg]; arms and runs unless running, then holds settle_s."""
        self.check_stroke(angle, angle)
        self.link.hold(angle)
        if self.params.get("mode") != "hold":
            self.params.set("mode", "hold")
        self._ensure_running(settle_s)

    @contextlib.contextmanager
    def _feedforward(self, profile: Profile | None):
        """The run inside plays profile, loaded and switched on (parameter ffwd) for it,
        or no profile if None; on every path out ffwd is put back as it was found (a
        vanished device keeps what it has)."""
        before = self.params.get("ffwd")
        try:
            if before != "off":  # a profile left on, or one loaded before: none plays now
                self.params.set("ffwd", "off")
            if profile is not None:
                load_profile(self.link, profile)
                self.params.set("ffwd", "on")
            yield
        finally:
            with contextlib.suppress(SmactlError, LinkError, DeviceError):
                if self.params.get("ffwd") != before:
                    self.params.set("ffwd", before)

    def profile_gain_changes(self, profile: Profile | None) -> dict:
        """The gains profile was learned with that differ from the device's (at the
        parameter's resolution), name -> (the device's value, the profile's); {} for None
        or a profile without them. ProfileLawError when the profile is for another law
        than the device runs. Reads only."""
        if profile is None or profile.law is None:
            return {}
        law = self.params.get("law")
        if law != profile.law:
            raise ProfileLawError(f"the feed-forward profile was learned with law "
                                  f"{profile.law}; the device runs {law} (params set "
                                  f"law={profile.law}, or a profile learned with {law})")
        changes = {}
        for name, value in profile.gains.items():
            now, q = self.params.get(name), param_named(name)
            if q.to_raw(now) != q.to_raw(value):
                changes[name] = (now, value)
        return changes

    @contextlib.contextmanager
    def profile_gains_applied(self, profile: Profile | None):
        """Inside, the device runs with the gains profile was learned with: those that
        differ (profile_gain_changes, yielded; ProfileLawError before anything is written)
        are written, and put back as found on every path out (a vanished device keeps
        what it has)."""
        changes = self.profile_gain_changes(profile)
        written: list[str] = []
        try:
            for name, (_, value) in changes.items():
                self.params.set(name, value)
                written.append(name)
            yield changes
        finally:
            for name in reversed(written):
                with contextlib.suppress(SmactlError, LinkError, DeviceError):
                    self.params.set(name, changes[name][0])

    def _settle_with_first_knot(self) -> None:
        """Mode stream, which holds the hold setpoint until its first setpoint comes: the
        same reference as the hold, but a timed mode, so a profile plays its first knot
        while the loop settles (mode hold plays none)."""
        self.params.set("mode", "stream")

    def run(self, trajectory: str | Sequence[tuple[float, float]], start: float | None = None,
            settle_s: float = 3.0, ffwd: Profile | None = None) -> RunResult:
        """Play a trajectory and return when it has finished (the loop keeps holding).

        trajectory is a paper preset (low, mid, high) or moves (to_deg, seconds), at most
        the schema's traj_queue, played from start [deg]. The loop first holds the start for settle_s.
        ffwd, a feed-forward profile (smactl.wire.ffwd), plays for this run only: its
        first knot while the loop holds the start, its tick 0 at the trajectory's start;
        the parameter ffwd is put back on every path (without one, no profile plays). A
        profile with a law: ProfileLawError before anything moves if the device runs
        another, else its gains for this run (profile_gains_applied).
        """
        self._need_serial("trajectories")
        _check_profile(ffwd)
        preset = isinstance(trajectory, str)
        if preset and trajectory not in p.PAPER_PRESETS:
            raise ValueError(f"trajectory must be one of {sorted(p.PAPER_PRESETS)} "
                             "or a list of moves")
        if start is None:
            start = PRESET_START_DEG
        if not preset:
            check_moves(trajectory)
            targets = [to for to, _ in trajectory]
            self.check_stroke(min(start, *targets), max(start, *targets))
        with self.profile_gains_applied(ffwd):
            self.hold(start, settle_s=0.0)
            self.link.command("traj_clear")
            if preset:
                self.link.command("traj_preset", speed=p.PAPER_PRESETS[trajectory])
            else:
                for to, seconds in trajectory:
                    self.link.command("traj_append", to=p.to_q16(to),
                                      ticks=round(seconds * 1000))
            ticks = self.link.command("traj_start")["ticks"]
            with self._feedforward(ffwd):
                if ffwd is not None:
                    self._settle_with_first_knot()
                self.keepalive(settle_s)
                begin = tick_add(self.link.set("mode", "traj"), 1)  # playback: the next tick
                self._note_write("mode", "traj")
                end = tick_add(begin, ticks)
                self.keepalive(ticks / 1000 + 5.0,
                               until=lambda st: ticks_until(st["tick"], end) <= 0)
            self.link.hold(start if preset else float(trajectory[-1][0]))  # where it ended
            self.params.set("mode", "hold")
        return RunResult(begin, ticks)

    def stream(self, angles: Iterable[float], settle_s: float = 1.0,
               ffwd: Profile | None = None) -> RunResult:
        """Play setpoints [deg], one per 1 ms tick, with flow control; returns when played.

        angles may be any iterable, consumed as it plays (a file of any length). A sequence
        is checked against the stroke before anything moves; an iterator is checked by
        the device, chunk by chunk (check_stroke() it first if you can). ffwd plays as
        for run(): its first knot while the loop holds the first setpoint, its tick 0 at
        the first setpoint's tick, its law checked and its gains for this stream."""
        self._need_serial("streams")
        _check_profile(ffwd)
        if isinstance(angles, Sequence):
            if not angles:
                raise ValueError("no setpoints")
            self.check_stroke(min(angles), max(angles))
        source = iter(angles)
        chunk = p.SCHEMA["protocol"]["stream_max"]
        part = list(islice(source, chunk))
        if not part:
            raise ValueError("no setpoints")
        with self.profile_gains_applied(ffwd):
            self.hold(part[0])
            with self._feedforward(ffwd):
                self._settle_with_first_knot()
                self.keepalive(settle_s)
                begin, count, last = self._stream_from(part, source)
            self.link.hold(last)
            self.params.set("mode", "hold")
        return RunResult(begin, count)

    def _stream_from(self, part: list, source: Iterator[float]) -> tuple[int, int, float]:
        """Stream part, then the rest of source, in chunks with the device's flow control
        from STREAM_LEAD_TICKS ahead, and wait until the last has played; the first
        setpoint's tick, the count and the last setpoint."""
        chunk = p.SCHEMA["protocol"]["stream_max"]
        begin = next_tick = tick_add(self.status()["tick"], STREAM_LEAD_TICKS)
        count, last = 0, part[0]
        while part:
            free = self.link.command("stream", start_tick=next_tick,
                                     angles=[p.to_q16(a) for a in part])["free"]
            next_tick = tick_add(next_tick, len(part))
            count, last = count + len(part), part[-1]
            while free < chunk:  # the device buffer is full: wait while it plays
                time.sleep(chunk / 2000)
                st = self._checked_status()
                free = p.SCHEMA["protocol"]["stream_buffer"] - \
                    (ticks_until(st["tick"], next_tick) - 1)
            part = list(islice(source, chunk))
        drain_s = 5.0 + STREAM_LEAD_TICKS / 1000 + p.SCHEMA["protocol"]["stream_buffer"] / 1000
        self.keepalive(drain_s, until=lambda st: ticks_until(st["tick"], next_tick) <= 0)
        return begin, count, last

    def _need_serial(self, what: str) -> None:
        """UnsupportedError before anything moves on a link without `what`."""
        if self.link.kind == "can":
            raise UnsupportedError(f"{what} are not available over CAN (use the serial link)")

    # --- telemetry ----------------------------------------------------------------------
    def start_telemetry(self, signals: Iterable[str] = ALL_SIGNALS, decimation: int = 1) -> None:
        """Stream the named signals every `decimation` ticks (1 = 1 kHz)."""
        if self.link.kind == "can":
            self.params.set("can_telem_ms", decimation)
            return
        self.params.set("telem_decimation", decimation)
        self.params.set("telem_signals", p.signal_mask(signals))

    def stop_telemetry(self) -> None:
        self.params.set("can_telem_ms" if self.link.kind == "can" else "telem_signals", 0)

    def subscribe(self, callback: Callable[[Telemetry], None] | None = None):
        """Call callback(t) in the reader thread for every record (keep it short), or with
        no callback return a Subscription to iterate over."""
        if callback is not None:
            with self._lock:
                self._callbacks = [*self._callbacks, callback]
            return callback
        sub = Subscription(self)
        self.subscribe(sub.put)
        return sub

    def unsubscribe(self, callback: Callable[[Telemetry], None]) -> None:
        with self._lock:
            self._callbacks = [c for c in self._callbacks if c is not callback]

    def _dispatch(self, t: Telemetry) -> None:
        for callback in self._callbacks:  # a copy-on-write list: no lock in the hot path
            try:
                callback(t)
            except Exception as exc:  # any error: the reader thread must live on
                # A failing subscriber (a full disk under a log) is dropped and reported to
                # the caller by the next status check; the link keeps working, so the
                # caller can still stop and disarm.
                self.unsubscribe(callback)
                if self.subscriber_error is None:
                    self.subscriber_error = SubscriberError(str(exc) or type(exc).__name__)

    def stats(self) -> LinkStats:
        """Frames, CRC errors, retransmits, telemetry records, gaps and device drops."""
        return self.link.stats()

    def jitter(self, reset: bool = False) -> dict:
        """The control loop's period jitter: periods, p50_us, p99_us, max_us (|period - 1 ms|)
        and missed (skipped 1 ms periods); reset clears the statistics after reading."""
        out = self.link.command("loop_jitter", reset=int(reset))
        out.pop("tick", None)
        return out

    # --- life cycle ---------------------------------------------------------------------
    def close(self) -> None:
        """Stop telemetry is not attempted: closing must work on a vanished device too."""
        if self.is_open:
            self.is_open = False
            self.link.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def connect(device: str, bitrate: int = 500000, identify: bool = True) -> Device:
    """Open `sim`, `can:<interface>:<channel>[:<node>]`, a serial path or a pyserial URL
    (socket://host:port) and, unless identify is false, run the handshake."""
    dev = Device(open_link(device, bitrate))
    return identified(dev) if identify else dev


def identified(dev: Device) -> Device:
    """dev after the handshake; closed if the handshake fails or is interrupted."""
    try:
        dev.identify()
    except BaseException:
        dev.close()
        raise
    return dev


__all__ = [
    "ALL_SIGNALS",
    "BadInputError",
    "CancelledError",
    "Device",
    "DeviceError",
    "DeviceFaultError",
    "DeviceVanishedError",
    "LinkError",
    "LinkStats",
    "MismatchError",
    "MissingPackageError",
    "NoDeviceError",
    "OutOfStrokeError",
    "OverriddenError",
    "ParamValueError",
    "Params",
    "PortBusyError",
    "Profile",
    "ProfileLawError",
    "RunResult",
    "SmactlError",
    "SubscriberError",
    "Subscription",
    "Telemetry",
    "UnsupportedError",
    "UsageError",
    "connect",
    "identified",
]
