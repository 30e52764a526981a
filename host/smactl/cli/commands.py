"""The CLI's device commands: each takes the parsed arguments and returns an exit code.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

smactl.cli imports this module only when a device command runs, so `smactl --help` stays
fast. Signals are deferred as smactl.device.session describes: SIGINT, SIGTERM and SIGHUP
never interrupt code here.
"""

from __future__ import annotations

import argparse
import array
import contextlib
import csv
import json
import math
import os
import sys
import time

from smactl.device import api, session
from smactl.wire import codec as p
from smactl.wire import strict

MOVES_HEADER = ["to_deg", "seconds"]
STREAM_COLUMN = "theta_d"  # the name of the setpoint column in a stream file's header
# An hour of setpoints at 1 kHz, held as Q16.16 (4 bytes each, 14.4 MB): a stream is read
# and checked whole before anything moves, so its memory is bounded here.
STREAM_MAX_SETPOINTS = 3_600_000


def dispatch(name: str, args: argparse.Namespace) -> int:
    """Run the command name with signals deferred; 128 + N after stop signal N.

    tune computes for minutes first: signals interrupt that at once (smactl.cli's handlers)
    and are deferred only once it opens the device."""
    return session.run_deferred(globals()[name], args, defer=name != "tune")


def info(args: argparse.Namespace) -> int:
    with session.connect(args) as dev:
        out = {}
        for key, value in dev.info.items():
            if key != "chunk":
                out[key] = value
            if key == "hw_cause":  # named from the schema
                out["hw_causes"] = p.hw_cause_names(value)
        out.update(transport=dev.transport, device=args.device)
        out.update({k: v for k, v in dev.status().items() if k != "fault"})
        # The device's receive (CRC, COBS, size, duplicate), telemetry and loop counters.
        out.update({k: v for k, v in dev.stats().device.items() if k not in ("fault", "tick")})
        if dev.transport != "can":
            out["loop_jitter"] = dev.jitter()
        if "firmware_version" in out:
            fw = out["firmware_version"]
            out["firmware_version"] = p.format_version(fw)
            out["schema_hash"] = f"0x{out['schema_hash']:08x}"
        if args.json:
            print(json.dumps(out, indent=2))
        else:
            if "loop_jitter" in out:
                j = out["loop_jitter"]
                out["loop_jitter"] = (f"p50 {j['p50_us']} us, p99 {j['p99_us']} us, max "
                                      f"{j['max_us']} us; {j['missed']} missed of "
                                      f"{j['periods']} periods")
            for k, v in out.items():
                print(f"{k:18} {v}")
    return 0


def params(args: argparse.Namespace) -> int:
    fmt = session.format_value
    with session.connect(args) as dev:
        action = args.params_action
        if action == "list":
            for v in dev.params.list():
                r = v.row()
                rng = "|".join(r["range"]) if v.param.type == "enum" else \
                    f"[{fmt(r['range'][0])}, {fmt(r['range'][1])}]"
                flag = "" if r["runtime"] else "  (not while running)"
                print(f"{r['name']:18} {fmt(r['value']):>12} {r['unit']:12} {rng}{flag}")
        elif action == "get":
            for name in args.names:
                print(f"{name} = {fmt(dev.params.get(name))} {p.PARAMS[name].unit}".rstrip())
        elif action == "set":
            values = dict(session.assignments(args.assignments))
            dev.params.write(values)  # all or nothing
            for name in values:
                print(f"{name} = {fmt(dev.params.get(name))}")
        elif action == "save":
            dev.params.save()
        elif action == "reset":
            dev.params.reset()
        elif action == "export":
            values = dev.params.export()  # read whole first: a failed write writes nothing
            if args.file == "-":
                print(json.dumps(values, indent=2))
            else:
                api.write_file_atomic(args.file, json.dumps(values, indent=2) + "\n")
        elif action == "import":
            changed = dev.params.import_(_read_json(args.file))
            print("changed: " + (", ".join(changed) or "nothing"))
    return 0




def _read_json(path: str) -> dict:
    """The JSON object of a file, or of stdin for -."""
    if path == "-":
        return api.load_json_object(sys.stdin, "stdin")
    try:
        with open(path) as f:
            return api.load_json_object(f, path)
    except OSError as exc:
        raise api.BadInputError(f"{path}: cannot read ({exc.strerror})") from None


def action(args: argparse.Namespace) -> int:
    with session.connect(args) as dev:
        getattr(dev, args.action)()
        print(dev.status()["state"])
    return 0


class _Session:
    """The device of a running command, and the state the command left it in."""

    def __init__(self, dev: api.Device):
        self.dev, self.final_state = dev, "unknown"


@contextlib.contextmanager
def _running_session(args: argparse.Namespace):
    """A device that is logged if --log is given, watched for other clients (any change
    of state, mode or law it did not make ends the command, exit 10), and left stopped,
    disarmed and in the mode it was found in.

    No signal interrupts the shutdown (see the module's docstring)."""
    session.check_log_format(args.log)
    with session.connect(args) as dev, session.restoring(dev, session.SESSION_PARAMS):
        running = _Session(dev)
        writer = session.start_logging(dev, args.log) if args.log else None
        ok = False
        try:
            dev.watch()
            yield running
            ok = True
        finally:
            dev.unwatch()
            running.final_state = session.safe_stop(dev)
            if writer:
                session.end_logging(dev, writer)
                if ok:  # an error is the only line on stderr
                    print(f"logged {writer.rows} records to {args.log}", file=sys.stderr)


def _warn_no_watchdog(dev: api.Device) -> None:
    if dev.params.get("link_timeout_ms") == 0:
        print("smactl: warning: link_timeout_ms is 0 (simulator only): nothing stops the "
              "current if this host dies", file=sys.stderr)


def hold(args: argparse.Namespace) -> int:
    with _running_session(args) as running:
        dev = running.dev
        _warn_no_watchdog(dev)
        dev.hold(args.angle)
        dev.keepalive(args.duration if args.duration else math.inf)
    print(f"held {args.angle:.15g} deg; the device is {running.final_state}")
    return 0


class _Progress:
    """Live statistics on stderr once a second (a rewritten line on a terminal)."""

    def __init__(self, dev: api.Device, writer, duration: float | None):
        self.dev, self.writer, self.duration = dev, writer, duration
        self.t0 = self.last = time.monotonic()
        self.rows0 = 0
        self.tty = sys.stderr.isatty()

    def tick(self, final: bool = False) -> None:
        now = time.monotonic()
        if not final and now - self.last < 1.0:
            return
        s = self.dev.stats()
        rate = (self.writer.rows - self.rows0) / max(now - self.last, 1e-9)
        total = f"/{self.duration:g}" if self.duration else ""
        dropped = (s.device_dropped - self.writer.dropped_base) & 0xFFFFFFFF if s.telemetry else 0
        line = (f"{now - self.t0:6.1f}{total} s  {self.writer.rows} records  {rate:6.0f}/s  "
                f"gaps {s.telemetry_gaps}  dropped {dropped} (device total "
                f"{s.device_dropped})  crc {s.crc_errors}  retransmits {s.retransmits}")
        end = "\n" if final or not self.tty else ""
        print(("\r" if self.tty else "") + line, end=end, file=sys.stderr, flush=True)
        self.last, self.rows0 = now, self.writer.rows


def log(args: argparse.Namespace) -> int:
    """Record; the device's state, mode and law are watched like a running command's:
    a change by another client stops the device if it runs, and ends the log (exit 10)."""
    session.check_log_format(args.out, args.format)
    with session.connect(args) as dev, session.restoring(dev, session.TELEMETRY_PARAMS):
        writer = session.start_logging(dev, args.out, args.format)
        progress = _Progress(dev, writer, args.duration)
        try:
            dev.watch()
            deadline = time.monotonic() + args.duration if args.duration else math.inf
            while time.monotonic() < deadline and not session.signals_received:
                # Feeds the watchdog; notices a vanished device and another client.
                dev.check_watched(dev.status())
                if dev.subscriber_error is not None:
                    raise dev.subscriber_error
                progress.tick()
                time.sleep(api.HEARTBEAT_S)
        except api.OverriddenError:
            session.safe_stop(dev)
            raise
        finally:
            dev.unwatch()
            session.end_logging(dev, writer)
            progress.tick(final=True)
    return 0


def _csv_rows(path: str):
    """(line number, cells) of the data rows of a CSV file (- for stdin): blank rows and
    # comments skipped; BadInputError for a file that cannot be read as text CSV."""
    try:
        with contextlib.nullcontext(sys.stdin) if path == "-" else \
                open(path, newline="") as f:
            reader = csv.reader(f)
            for cells in reader:
                if cells and any(c.strip() for c in cells) and not cells[0].startswith("#"):
                    yield reader.line_num, [c.strip() for c in cells]
    except OSError as exc:
        raise api.BadInputError(f"{path}: cannot read ({exc.strerror})") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise api.BadInputError(f"{path}: not a CSV text file ({exc})") from None


def _table(path: str, header: list[str] | None, last: str | None = None):
    """(line number, cells) of a CSV table's data rows. The first row is a header only
    if none of its cells is a number, and then it must be header (or, with last, name
    its last column last); every row has the first row's number of cells."""
    width = None
    for k, (line, cells) in enumerate(_csv_rows(path)):
        if width is None:
            width = len(cells)
        elif len(cells) != width:
            raise api.BadInputError(f"{path}:{line}: {len(cells)} cells, the first row has "
                                    f"{width}")
        if k == 0 and not any(strict.is_number(c) for c in cells):
            if (header is not None and cells != header) or (last and cells[-1] != last):
                want = ",".join(header) if header is not None else \
                    f"one naming its last column {last}"
                raise api.BadInputError(f"{path}:{line}: {','.join(cells)!r} has no number, so "
                                        f"it is a header, and a header must be {want}")
            continue
        yield line, cells


def _number(path: str, line: int, text: str, what: str) -> float:
    try:
        return strict.finite(text)
    except ValueError:
        raise api.BadInputError(f"{path}:{line}: {what} {text!r} is not a finite "
                                "number") from None


def _read_moves(path: str) -> list[tuple[float, float]]:
    """The moves of a CSV of to_deg,seconds rows (an optional header first), checked."""
    moves = []
    for line, cells in _table(path, MOVES_HEADER):
        if len(cells) != 2:
            raise api.BadInputError(f"{path}:{line}: want to_deg,seconds, not {len(cells)} cells")
        to = _number(path, line, cells[0], "to_deg")
        seconds = _number(path, line, cells[1], "seconds")
        if not 0 <= seconds <= api.MOVE_MAX_S:
            raise api.BadInputError(f"{path}:{line}: seconds {seconds:g} outside "
                                    f"[0, {api.MOVE_MAX_S}]")
        moves.append((to, seconds))
    most = p.SCHEMA["protocol"]["traj_queue"]
    if not 1 <= len(moves) <= most:
        raise api.BadInputError(f"{path}: {len(moves)} moves; a trajectory has 1 to {most}")
    return moves


def _read_stream(path: str) -> tuple[array.array, float, float]:
    """The setpoints of a stream file (- for stdin), read and checked whole before
    anything moves: the last column of every row, as Q16.16 as the device takes them
    (an optional header naming that column theta_d), and the lowest and highest.
    BadInputError naming the line of a bad row, for no setpoints or for more than
    STREAM_MAX_SETPOINTS; a stop signal meanwhile ends it (nothing has moved)."""
    values = array.array("i")
    low, high = math.inf, -math.inf
    for line, cells in _table(path, None, last=STREAM_COLUMN):
        if session.signals_received:
            raise api.CancelledError("stopped while reading " + path)
        if len(values) == STREAM_MAX_SETPOINTS:
            raise api.BadInputError(f"{path}:{line}: more than {STREAM_MAX_SETPOINTS} "
                                    "setpoints (an hour at 1 kHz)")
        angle = _number(path, line, cells[-1], "setpoint")
        raw = p.to_q16(angle)
        if not -(1 << 31) <= raw < 1 << 31:
            raise api.BadInputError(f"{path}:{line}: setpoint {cells[-1]} deg is beyond a "
                                    "Q16.16 angle's range (+-32768 deg)")
        values.append(raw)
        low, high = min(low, angle), max(high, angle)
    if not values:
        raise api.BadInputError(f"{path}: no setpoints")
    return values, low, high


def _read_profile(args: argparse.Namespace):
    """The feed-forward profile of --ffwd FILE.csv, read and checked whole before the
    device is opened (BadInputError naming FILE:LINE, exit 12), or None without one."""
    if args.ffwd is None:
        return None
    from smactl.wire.ffwd import Profile

    return Profile.load(args.ffwd)


def _say_profile_gains(ffwd, changes: dict) -> None:
    """One line on stderr naming the gains a profile that carries its own plays with
    (changes: Device.profile_gain_changes); nothing for a profile without them."""
    if ffwd is None or ffwd.law is None:
        return
    if changes:
        shown = ", ".join(f"{name} = {new:.9g} (the device's {old:.9g})"
                          for name, (old, new) in changes.items())
        print(f"the profile's {ffwd.law} gains for this run: {shown}; put back after",
              file=sys.stderr)
    else:
        print(f"the profile's law ({ffwd.law}) and gains are the device's", file=sys.stderr)


def _with_profile(ffwd) -> str:
    """What the summary line adds for a run with a feed-forward profile."""
    return "" if ffwd is None else \
        f" with a feed-forward profile of {ffwd.knots.size} knots every {ffwd.knot_ticks} ms"


def run(args: argparse.Namespace) -> int:
    trajectory = args.trajectory if args.trajectory in p.PAPER_PRESETS else \
        _read_moves(args.trajectory)
    ffwd = _read_profile(args)
    with _running_session(args) as running:
        _warn_no_watchdog(running.dev)
        _say_profile_gains(ffwd, running.dev.profile_gain_changes(ffwd))
        r = running.dev.run(trajectory, start=args.start, settle_s=args.settle, ffwd=ffwd)
        print(f"played {r.ticks} ticks from device tick {r.start_tick}{_with_profile(ffwd)}")
    return 0


def stream(args: argparse.Namespace) -> int:
    setpoints, low, high = _read_stream(args.file)  # once, whole, before the device opens
    ffwd = _read_profile(args)
    with _running_session(args) as running:
        dev = running.dev
        _warn_no_watchdog(dev)
        dev.check_stroke(low, high)
        _say_profile_gains(ffwd, dev.profile_gain_changes(ffwd))
        r = dev.stream((raw / p.Q16 for raw in setpoints), settle_s=args.settle, ffwd=ffwd)
        print(f"streamed {r.ticks} setpoints from device tick {r.start_tick}"
              f"{_with_profile(ffwd)}")
    return 0


def plot(args: argparse.Namespace) -> int:
    import pathlib

    from smactl.study import plotting
    from smactl.wire import logio

    out = args.out or str(args.log).rsplit(".", 1)[0] + ".png"
    if not pathlib.Path(out).suffix:
        out += ".png"  # what matplotlib would write; print the name it gets
    log = logio.read_log(args.log, need=plotting.PLOT_COLUMNS)
    try:
        plotting.plot_log(log, out, title=args.title)
    except OSError as exc:
        raise api.BadInputError(f"{out}: cannot write ({exc.strerror or exc})") from None
    print(out)
    return 0


def live(args: argparse.Namespace) -> int:
    from smactl.study import plotting

    with session.connect(args) as dev, session.restoring(dev, session.TELEMETRY_PARAMS):
        dev.start_telemetry(("theta_d", "theta", "u"), 1)
        frames = plotting.live(dev, duration=args.duration)
        print(f"{frames} frames drawn", file=sys.stderr)
    return 0


def sim(args: argparse.Namespace) -> int:
    from smactl.sim.sitl import Sitl

    plant = None
    if getattr(args, "plant", None):
        from smactl.sim import plantfile

        plant = plantfile.load(args.plant)  # checked before the SITL starts
    if args.nvm:
        _check_nvm(args.nvm)
    external = getattr(args, "external_plant", None)
    if external:
        from smactl.sim.paced import check_address

        check_address(external)
    with Sitl("--realtime", "--stop-with-parent", "--can", "pty",
              *(["--nvm", args.nvm] if args.nvm else []), plant=plant,
              external=external) as s:
        print(f"uart {s.uart}\ncan  {s.can} (slcan: -d can:slcan:{s.can})", flush=True)
        while s.proc.poll() is None and not session.signals_received:
            time.sleep(0.05)
        if not session.signals_received:
            last = (s.proc.stderr.read().strip().splitlines() or ["no message"])[-1]
            raise api.DeviceVanishedError(f"sim: the SITL exited with code "
                                          f"{s.proc.returncode} ({last})")
    return 0


def _check_nvm(path: str) -> None:
    """The SITL's parameter file can be opened for update (it is created if missing)."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise api.BadInputError(f"--nvm {path}: cannot open ({exc.strerror})") from None
    os.close(fd)


def tune(args: argparse.Namespace) -> int:
    from smactl.study import executor
    from smactl.study import tune as rules

    with executor.pool(args.jobs, args.scheduler) as pool:
        if args.which == "pid":
            gains, _ = rules.tune_pid(pool.map, args.seed, args.iterations)
            values = {"pid_kp": gains["kp"], "pid_ki": gains["ki"], "pid_kd": gains["kd"]}
        else:
            values = {"mbar": rules.tune_mbar(pool.map, {}, args.seed).chosen}
    for name, value in values.items():
        print(f"{name} = {value:.6g} {p.PARAMS[name].unit}")
    if args.apply:
        session.defer_signals()
        with session.connect(args) as dev:
            dev.params.write(values)  # all or nothing
            # Read back in the same session: with -d sim the device ends with this command.
            for name in values:
                print(f"{name} = {session.format_value(dev.params.get(name))} on {args.device}")
    return 0


def learn(args: argparse.Namespace) -> int:
    """`learn TRAJ --runs N`: ILC on the device (smactl.study.ffwd.learn_on_device), the
    best run's profile written to --out. Everything is checked before the device opens."""
    from smactl.study import ffwd
    from smactl.wire.ffwd import Profile

    ffwd.check_out(args.out)
    start = Profile.load(args.start) if args.start else None
    plant = ffwd.load_plant(args.plant) if args.plant else None
    with _running_session(args) as running:
        dev = running.dev
        _warn_no_watchdog(dev)
        # Every run learns with the gains --start was learned with, if it carries them.
        with dev.profile_gains_applied(start) as changes:
            _say_profile_gains(start, changes)
            if plant is not None:
                print(f"choosing the update's design on {args.plant} ...", file=sys.stderr)
            design, law = ffwd.device_design(dev, plant, args.trajectory)
            print(f"learning {args.trajectory} on {args.device} ({law}): {design.describe()}",
                  file=sys.stderr)
            learner = ffwd.learn_on_device(
                dev, args.trajectory, args.runs, design, args.settle, start,
                cancelled=lambda: bool(session.signals_received), patience=None if args.all_runs else ffwd.PATIENCE,
                progress=lambda j, run: print(f"run {j + 1:2d}: RMS {run.rms:.4f} deg (measured "
                                              f"angle), max |u| {run.max_u:.3f} A", flush=True))
            best = ffwd.with_device_law(learner.best(), dev)  # the law and gains it ran with
    if session.signals_received:
        return 0  # stopped between runs: nothing written; run_deferred exits 128 + N
    ffwd.write_profile(best, args.out)
    h = learner.history
    why = "stopped improving" if learner.done else f"{len(h)} runs"
    print(f"best: run {learner.best_run + 1} of {len(h)} ({why}), RMS {learner.best_rms:.4f} "
          f"deg (run 1: {h[0]:.4f}); wrote {args.out}")
    return 0
