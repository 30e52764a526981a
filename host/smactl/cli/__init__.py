"""The smactl command line: one entry point, subcommands import their modules lazily.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Only argparse loads for `smactl --help`; commands.py (and through it pyserial, numpy,
python-can, matplotlib) loads when a command runs. docs/cli.md is the manual. The top floor
of the host: nothing below imports it.
"""

from __future__ import annotations

import signal
import sys

from smactl.device.signals import STOP_SIGNALS

_early_signals: list[int] = []  # stop signals received before main() took over


def _record_early(signum, frame) -> None:
    _early_signals.append(signum)


# Run as the program (not imported by a library user or a test): a Ctrl-C while the
# imports below load is recorded, then main() ends with 128 + N instead of a traceback.
# `python -m smactl.cli` imports this package with sys.argv[0] "-m" before __main__ runs.
if sys.argv[0] == "-m" or sys.argv[0].rsplit("/", 1)[-1] == "smactl":
    for _sig in STOP_SIGNALS:
        signal.signal(_sig, _record_early)

# After the handlers, which cover these imports.
import argparse  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import traceback  # noqa: E402

from smactl.wire import strict  # noqa: E402

# Exit codes of the errors raised outside errors.SmactlError, whose subclasses carry
# their own (no device 3, busy 4, vanished 5, device fault 8, missing package 11, bad
# input file 12; docs/cli.md); argparse exits 2 on a usage error, a signal 128 + N.
EXIT_ERROR, EXIT_MISMATCH, EXIT_PARAM, EXIT_TIMEOUT, EXIT_REFUSED = 1, 6, 7, 9, 10
PARAM_ERRORS = ("out_of_range", "unknown_param", "wrong_type", "not_while_running",
                "inconsistent")
# Longest --duration and --settle: a typo such as 1e12 must not mean "forever".
DURATION_MAX_S, SETTLE_MAX_S = 366 * 86400, 3600


class Interrupted(Exception):
    """A stop signal during a command without a device (device commands defer them)."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


def _interrupt(signum, frame) -> None:
    raise Interrupted(signum)


class _Parser(argparse.ArgumentParser):
    """Usage errors in one line on stderr, like every other error (exit 2)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _number(text: str, low: float, high: float, what: str, low_open: bool = False) -> float:
    try:
        value = strict.number(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value < low or value > high or (low_open and value == low):
        raise argparse.ArgumentTypeError(
            f"{text!r}: want {what} in {'(' if low_open else '['}{low:g}, {high:g}]")
    return value


def _duration(text: str) -> float:
    return _number(text, 0, DURATION_MAX_S, "seconds", low_open=True)


def _settle(text: str) -> float:
    return _number(text, 0, SETTLE_MAX_S, "seconds")


def _current(text: str) -> float:
    return _number(text, 0, 100, "amperes", low_open=True)  # the device checks its limits


def _whole(low: int, high: int | None = None, what: str = "a whole number"):
    """An argparse type: a whole number in [low, high] (decimal digits only)."""
    def parse(text: str) -> int:
        try:
            value = strict.whole(text)
        except ValueError:
            value = None
        if value is None or value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(
                f"{text!r}: want {what} " + (f"in [{low}, {high}]" if high is not None
                                              else f">= {low}"))
        return value

    return parse


_count = _whole(1)  # runs, particles, iterations
_seed = _whole(0)
_jobs = _whole(0, what="a whole number (0 = all cores)")  # local pool size


def _key_value(text: str) -> str:
    if "=" not in text or text.startswith("="):
        raise argparse.ArgumentTypeError(f"{text!r}: want KEY=VALUE")
    return text


def _angle(text: str) -> float:
    return _number(text, -1e6, 1e6, "a finite angle [deg]")  # the device checks the stroke


def _scheduler(text: str) -> str:
    """A Dask scheduler address, tcp://HOST:PORT (from --scheduler or $SMACTL_SCHEDULER)."""
    host, _, port = text.removeprefix("tcp://").rpartition(":")
    if not text.startswith("tcp://") or not host or not port.isdigit() \
            or not 0 < int(port) < 65536 or "/" in host:
        raise argparse.ArgumentTypeError(f"{text!r}: want tcp://HOST:PORT (a Dask "
                                         "scheduler, from --scheduler or $SMACTL_SCHEDULER)")
    return text


def add_pool_arguments(parser: argparse.ArgumentParser) -> None:
    """--jobs and --scheduler of a sweep, for executor.pool(args.jobs, args.scheduler)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=_jobs, help="local worker processes (0 = all cores, the "
                                                  "default without a scheduler)")
    where.add_argument("--scheduler", type=_scheduler, default=os.environ.get("SMACTL_SCHEDULER"),
                       help="run the tasks on this Dask cluster, tcp://HOST:PORT (default: "
                            "$SMACTL_SCHEDULER; needs smactl[cluster]; docs/cluster.md)")


def _experiment(args: argparse.Namespace) -> int:
    if args.which == "robustness":
        from smactl.study import robustness

        return robustness.run_robustness(args)
    if args.via == "sitl":
        from smactl.study import via_sitl

        return via_sitl.run_paper(args)
    if args.via == "s626":
        from smactl.sim import s626
        from smactl.study import via_sitl

        return via_sitl.run_paper(args, "s626", s626.over_plant)
    if args.via == "qemu":
        from smactl.study import via_qemu

        return via_qemu.run_paper(args)
    from smactl.study import experiment

    args.out = args.out or "out/paper"
    return experiment.run_paper(args)


def _command(name: str):
    """A handler that imports commands.py only when the command runs."""

    def handler(args: argparse.Namespace) -> int:
        from smactl.cli import commands

        return commands.dispatch(name, args)  # with stop signals deferred

    return handler


def _call(module: str, name: str):
    """A handler that imports smactl.<module> (e.g. study.fit) only when the command runs."""

    def handler(args: argparse.Namespace) -> int:
        import importlib

        return getattr(importlib.import_module(f"smactl.{module}"), name)(args)

    return handler


def _characterize(args: argparse.Namespace) -> int:
    from smactl.study import sim_characterize

    return sim_characterize.main(["--out", args.out])


class _Device(argparse.Action):
    """-d/--device, noting that it was given: `tune` runs on a device named on the command
    line, in-process without one ($SMACTL_DEVICE alone keeps the in-process default)."""

    def __call__(self, parser, namespace, values, option_string=None):
        namespace.device, namespace.device_given = values, True


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="smactl", description="Command, tune, log and simulate the smactl SMA controller.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    parser.add_argument("-d", "--device", default=os.environ.get("SMACTL_DEVICE"),
                        action=_Device,
                        help="sim, sim:PLANT.toml, external:unix:PATH|tcp:PORT (a plant "
                             "server, faster than real time), a serial path, a pyserial URL "
                             "(socket://HOST:PORT), unix:PATH or "
                             "can:INTERFACE:CHANNEL[:NODE] (default: $SMACTL_DEVICE)")
    parser.add_argument("--bitrate", type=_count, default=500000, help="CAN bitrate")
    parser.set_defaults(device_given=False)
    sub = parser.add_subparsers(dest="command", required=True)
    _device_commands(sub)

    exp = sub.add_parser("experiment", help="rerun the paper's experiments on the simulated rig")
    exp_sub = exp.add_subparsers(dest="which", required=True)
    paper = exp_sub.add_parser("paper", help="Tables 2-4 and Figs. 2, 5, 6, 7, 9 of the paper")
    paper.add_argument("--out", help="output directory (default: out/paper in process; with "
                                     "--via, results.json only when given)")
    paper.add_argument("--seed", type=_seed, default=1, help="noise and PSO seed (default: 1)")
    add_pool_arguments(paper)
    paper.add_argument("--pso-iterations", type=_count, default=100,
                       help="PSO iterations (paper: 100)")
    paper.add_argument("--via", choices=("inprocess", "sitl", "s626", "qemu"), default="inprocess",
                       help="sitl: run the paper's gains through the firmware app, protocol "
                            "and pty in lockstep, beside the in-process loop; qemu: the same "
                            "through the STM32F405 image on QEMU (processor in the loop); s626: "
                            "through the S626 bridge over its comedilib test double")
    paper.add_argument("--speeds", nargs="+", choices=("low", "mid", "high"),
                       default=["low", "mid", "high"], help="trajectories for --via")
    paper.set_defaults(func=_experiment)
    rob = exp_sub.add_parser("robustness", help="PSO-PID against the default TDE-HTSMC over "
                                                "the plant family (sim/variants/)")
    rob.add_argument("--out", default="out/robustness",
                     help="output directory (default: %(default)s)")
    rob.add_argument("--seed", type=_seed, default=1, help="noise and PSO seed (default: 1)")
    add_pool_arguments(rob)
    rob.add_argument("--pid-iterations", type=_count, default=20, help="PSO iterations, PID")
    rob.add_argument("--tde-iterations", type=_count, default=25, help="PSO iterations, TDE-HTSMC")
    rob.add_argument("--variants", nargs="+", help="only these (default: shipped and all)")
    rob.set_defaults(func=_experiment)

    sim = sub.add_parser("sim", help="start the SITL and print its endpoints (until Ctrl-C), "
                                     "or characterize the simulated rig")
    sim.add_argument("--nvm", help="parameter storage file of the SITL")
    plant = sim.add_mutually_exclusive_group()
    plant.add_argument("--plant", help="plant file (the sim/params.toml schema, e.g. from "
                                       "`smactl fit`) instead of sim/params.toml")
    plant.add_argument("--external-plant", metavar="unix:PATH|tcp:PORT",
                       help="a plant server (docs/external-plant.md) instead of the "
                            "simulated rig, in real time")
    sim.set_defaults(func=_command("sim"))
    sim_sub = sim.add_subparsers(dest="which")
    char = sim_sub.add_parser("characterize", help="plant curves: hysteresis, step responses")
    char.add_argument("--out", default="out/characterize")
    char.set_defaults(func=_characterize)
    _bridge_commands(sub)

    fit = sub.add_parser("fit", help="fit the plant model to a device characterization")
    fit.add_argument("dir", help="the --out directory of `smactl -d DEV characterize`")
    fit.add_argument("--out", required=True, help="plant file to write (FILE.toml; also "
                                                 "FILE.png and FILE.fit.json)")
    fit.set_defaults(func=_call("study.fit", "main"))

    check = sub.add_parser("worker-check", help="check that every worker of a Dask cluster "
                                                "runs this host's build (docs/cluster.md)")
    check.add_argument("--scheduler", type=_scheduler, default=os.environ.get("SMACTL_SCHEDULER"),
                       required="SMACTL_SCHEDULER" not in os.environ,
                       help="tcp://HOST:PORT (default: $SMACTL_SCHEDULER)")
    check.set_defaults(func=_call("study.executor", "worker_check_main"))
    return parser


def _bridge(args: argparse.Namespace) -> int:
    from smactl.sim import s626

    return s626.bridge_main(args)


def _bridge_commands(sub) -> None:
    bridge = sub.add_parser("bridge", help="start a PC-side bridge to a rig, print its address")
    kinds = bridge.add_subparsers(dest="kind", required=True)
    s626 = kinds.add_parser("s626", help="the Sensoray S626 rig through comedi (docs/s626.md)")
    s626.add_argument("--comedi", default="/dev/comedi0", help="comedi device")
    s626.add_argument("--ai-chan", type=_whole(0, 15, "an AI channel"), default=0,
                      help="AI channel of the potentiometer (0..15)")
    s626.add_argument("--ai-range", type=_whole(0, 1, "an AI range"), default=1,
                      help="AI range: 0 = +-5 V, 1 = +-10 V")
    s626.add_argument("--ao-chan", type=_whole(0, 3, "an AO channel"), default=0,
                      help="AO channel of the V/I converter (0..3)")
    s626.add_argument("--uart", default="pty",
                      help="pty, tcp:PORT (127.0.0.1: any local user can connect) or "
                           "unix:PATH (a socket file of mode 0600)")
    s626.add_argument("--state-dir", help="parameter store (default $XDG_STATE_HOME/smactl/s626)")
    s626.add_argument("--sched-fifo", type=_whole(0, 99, "a priority"), default=80,
                      help="real-time priority (0 = off)")
    s626.add_argument("--double", nargs="*", metavar="KEY=VALUE", type=_key_value,
                      help="run over the comedilib test double instead of the card")
    s626.set_defaults(func=_bridge)


def _device_commands(sub) -> None:
    def add(name: str, handler: str, help: str) -> argparse.ArgumentParser:
        cmd = sub.add_parser(name, help=help)
        cmd.set_defaults(func=_command(handler))
        return cmd

    add("info", "info", "identify the device").add_argument(
        "--json", action="store_true", help="machine-readable output")
    prm = add("params", "params", "list, read, write, store and back up parameters")
    prm_sub = prm.add_subparsers(dest="params_action", required=True)
    prm_sub.add_parser("list", help="every parameter with value, unit and range")
    prm_sub.add_parser("get", help="read parameters").add_argument("names", nargs="+")
    prm_sub.add_parser("set", help="write NAME=VALUE ..., all or nothing") \
        .add_argument("assignments", nargs="+")
    prm_sub.add_parser("save", help="store the current set in non-volatile memory")
    prm_sub.add_parser("reset", help="every parameter back to its default")
    prm_sub.add_parser("export", help="all values as JSON (- for stdout)").add_argument("file")
    prm_sub.add_parser("import", help="write the values of a JSON file, all or nothing "
                                      "(- for stdin)").add_argument("file")
    for name, help in (("arm", "DISARMED -> ARMED"), ("disarm", "back to DISARMED"),
                       ("stop", "RUNNING -> ARMED (current off)"),
                       ("clear-faults", "FAULT -> DISARMED"), ("estop", "latch the estop fault")):
        add(name, "action", help).set_defaults(action=name.replace("-", "_"))
    hold = add("hold", "hold", "run the loop holding an angle until --duration or Ctrl-C")
    hold.add_argument("angle", type=_angle, help="[deg]")
    hold.add_argument("--duration", type=_duration, help="seconds (default: until Ctrl-C)")
    hold.add_argument("--log", help="write 1 kHz telemetry to this CSV")
    run = add("run", "run", "play a paper trajectory or a CSV of moves (to_deg,seconds)")
    run.add_argument("trajectory", help="low, mid, high or FILE.csv")
    run.add_argument("--log", help="write 1 kHz telemetry to this CSV")
    run.add_argument("--start", type=_angle, help="start angle [deg] (default 20)")
    run.add_argument("--settle", type=_settle, default=15.0,  # the paper's, as make run
                     help="hold the start first [s] (default: %(default)s, the paper's)")
    run.add_argument("--ffwd", metavar="FILE.csv",
                     help="feed-forward profile (t,current) played with the trajectory")
    stream = add("stream", "stream", "stream setpoints (one per 1 ms row, last CSV column)")
    stream.add_argument("file")
    stream.add_argument("--log", help="write 1 kHz telemetry to this CSV")
    stream.add_argument("--settle", type=_settle, default=1.0, help="hold the first first [s]")
    stream.add_argument("--ffwd", metavar="FILE.csv",
                        help="feed-forward profile (t,current) played from the first setpoint")
    log = add("log", "log", "record 1 kHz telemetry (stops cleanly on Ctrl-C/SIGTERM/SIGHUP)")
    log.add_argument("--duration", type=_duration, help="seconds (default: until stopped)")
    log.add_argument("--out", required=True, help="FILE.csv (or FILE.parquet with pyarrow)")
    log.add_argument("--format", choices=("csv", "parquet"), help="default: from the name")
    plot = add("plot", "plot", "θ vs θd, error and control input of a log, as PNG")
    plot.add_argument("log")
    plot.add_argument("--out", help="PNG path (default: next to the log)")
    plot.add_argument("--title")
    add("live", "live", "live plot of θ, θd and u").add_argument(
        "--duration", type=_duration, help="seconds (default: until the window closes)")
    char = sub.add_parser("characterize", help="open-loop current programme on the device: "
                                               "log, summary.json and figures in --out")
    char.add_argument("--out", required=True, help="output directory (missing or empty)")
    char.add_argument("--force", action="store_true",
                      help="replace a non-empty --out once the new record is complete")
    char.add_argument("--max-current", type=_current,
                      help="highest current [A] (default: the device's i_max and "
                           "i2t_continuous, whichever is lower)")
    char.set_defaults(func=_call("study.characterize", "device_main"))
    _autotune_command(sub)
    _feedforward_commands(sub, add)
    tune = add("tune", "tune", "the paper's tuning rules: on the device with -d (trajectory "
                               "runs), else on the simulated rig in-process; --apply writes")
    tune.add_argument("which", choices=("pid", "mbar", "tdesmc"))
    tune.add_argument("--seed", type=_seed, default=1)
    tune.add_argument("--iterations", type=_count, default=30,
                      help="PSO iterations (in-process pid)")
    add_pool_arguments(tune)  # in-process
    tune.add_argument("--apply", action="store_true", help="write the result to --device")
    where = tune.add_mutually_exclusive_group()
    where.add_argument("--on-device", action="store_true",
                       help="on the device even if it comes from $SMACTL_DEVICE")
    where.add_argument("--in-process", action="store_true",
                       help="on the simulated rig even with -d (which --apply writes to)")
    tune.add_argument("--budget", type=_count, default=48, help="PSO runs on the device")
    tune.add_argument("--particles", type=_count, default=8, help="PSO swarm on the device")
    tune.add_argument("--state", help="PSO state file: resumes an interrupted tuning")
    tune.add_argument("--trajectory", choices=("low", "mid", "high"), default="mid",
                      help="the device runs' trajectory (default: mid)")
    tune.add_argument("--settle", type=_settle, default=15.0,  # closed_loop.SETTLE_S
                      help="hold the start with the candidate first [s] (default: 15, as "
                           "in-process)")
    tune.add_argument("--cool", type=_settle, default=10.0,
                      help="at 0 A between PSO runs [s] (m-bar runs follow each other)")
    tune.set_defaults(func=_tune)


def _tune(args: argparse.Namespace) -> int:
    """`tune`: on the device (devtune.on_device) or in-process (commands.tune)."""
    from smactl.study import devtune

    if devtune.on_device(args):
        return devtune.main(args)
    if args.which == "tdesmc":
        from smactl.wire.errors import UsageError

        raise UsageError("tune tdesmc runs on the device only: give -d DEV")
    from smactl.cli import commands

    return commands.dispatch("tune", args)


def _feedforward_commands(sub, add) -> None:
    """`feedforward` (in-process, smactl.study.ffwd) and `learn` (on a device); docs/feedforward.md."""
    ff = sub.add_parser("feedforward", help="a feed-forward current profile for a trajectory "
                                            "from the plant model (ILC in-process, no device)")
    ff.add_argument("trajectory", choices=("low", "mid", "high"))
    ff.add_argument("--out", required=True, help="profile to write (FILE.csv, t,current)")
    ff.add_argument("--plant", help="plant file (e.g. from `smactl fit` or autotune's "
                                    "plant.toml; default: sim/params.toml)")
    ff.add_argument("--law", choices=("tdesmc", "pid", "lsmc"), default="tdesmc",
                    help="the feedback law the profile is for (default: %(default)s)")
    ff.add_argument("--mbar", type=lambda t: _number(t, 0, 0.00195, "A/(deg/s^2)", True),
                    help="the TDE laws' m-bar the device will run (default: half the "
                         "firmware's, the feed-forward law of docs/feedforward.md)")
    ff.add_argument("--runs", type=_whole(1, 200), default=30,
                    help="updates at most, each from 3 model runs (default: %(default)s)")
    ff.add_argument("--seed", type=_seed, default=101, help="first noise seed of the model")
    ff.set_defaults(func=_call("study.ffwd", "feedforward_main"))
    learn = add("learn", "learn", "learn a feed-forward profile on the device from repeated "
                                  "runs of a trajectory (ILC), the feedback law running")
    learn.add_argument("trajectory", choices=("low", "mid", "high"))
    learn.add_argument("--runs", type=_whole(1, 100), required=True, help="runs at most")
    learn.add_argument("--out", required=True, help="the best run's profile (FILE.csv)")
    learn.add_argument("--start", help="profile to start from (FILE.csv, e.g. from "
                                       "`smactl feedforward`; default: none)")
    learn.add_argument("--settle", type=_settle, default=15.0,
                       help="hold the start before each run [s] (default: %(default)s)")
    learn.add_argument("--plant", help="plant file (e.g. from `smactl fit`) to choose the "
                                       "learning gain, lead, Q-filter and integral time on "
                                       "(default: a share of the law's gain)")
    learn.add_argument("--all-runs", action="store_true",
                       help="do not stop when the RMS stops improving")
    learn.set_defaults(log=None)  # the runs are recorded by the learner, not logged


def _share(text: str) -> float:
    return _number(text, 0, 0.5, "a share")


def _autotune_command(sub) -> None:
    """`autotune` (smactl.study.autotune; docs/autotune.md)."""
    at = sub.add_parser("autotune", help="characterize, fit, tune both laws on the fit, verify "
                                         "on the device; --apply writes the better one")
    at.add_argument("--out", required=True, help="directory (missing, empty, or an autotune's "
                                                 "to resume)")
    at.add_argument("--force", action="store_true", help="start over in a non-empty --out")
    at.add_argument("--apply", action="store_true",
                    help="write the candidate the device measured as better")
    at.add_argument("--seed", type=_seed, default=1, help="PSO seed (default: 1)")
    at.add_argument("--jobs", type=_jobs, help="local worker processes (0 = all cores)")
    at.add_argument("--margin", type=_share, default=0.1,
                    help="the uncertainty set's +- share on convection and hysteresis")
    at.add_argument("--max-compute-s", type=lambda t: _number(t, 1, 3600, "seconds"),
                    default=300.0, help="bound on the fit and tuning's computation [s]")
    for law, particles, iterations in (("pid", 10, 12), ("tde", 12, 15)):
        at.add_argument(f"--{law}-particles", type=_count, default=particles)
        at.add_argument(f"--{law}-iterations", type=_count, default=iterations)
    at.add_argument("--max-current", type=_current, help="characterize's highest current [A]")
    at.add_argument("--set", nargs="+", type=_key_value, metavar="NAME=VALUE",
                    help="device parameters to write first (e.g. a thick wire's "
                         "i2t_continuous)")
    at.set_defaults(func=_call("study.autotune", "main"))


def exit_code(exc: BaseException) -> int:
    """The documented exit code of an error (docs/cli.md)."""
    from smactl.link.client import LinkError
    from smactl.wire import codec, errors

    if isinstance(exc, errors.SmactlError):
        return exc.exit_code
    if isinstance(exc, codec.MismatchError):
        return EXIT_MISMATCH
    if isinstance(exc, codec.DeviceError):
        return EXIT_PARAM if exc.name in PARAM_ERRORS else EXIT_REFUSED
    if isinstance(exc, (LinkError, TimeoutError)):
        return EXIT_TIMEOUT
    return EXIT_ERROR


def _quiet_stdout() -> None:
    """stdout's reader went away (`| head`): send what is left to /dev/null, so that
    neither this exit nor the interpreter's final flush reports a broken pipe."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # One rule for SIGINT, SIGTERM and SIGHUP: end cleanly, exit 128 + the signal number.
    # Device commands replace these handlers with deferring ones (commands.dispatch).
    for sig in STOP_SIGNALS:
        signal.signal(sig, _interrupt)
    try:
        if _early_signals:  # while the program started: nothing has run yet
            raise Interrupted(_early_signals[0])
        code = args.func(args)
        sys.stdout.flush()  # a reader that went away shows here, not in the exit's flush
        return code
    except Interrupted as exc:
        print(f"smactl: stopped by {exc}", file=sys.stderr)
        return 128 + exc.signum
    except BrokenPipeError:  # quiet, as a program that SIGPIPE ends (the device is safe)
        _quiet_stdout()
        return 128 + signal.SIGPIPE
    except Exception as exc:  # any error: one line unless --debug, the CLI's contract
        if args.debug:
            traceback.print_exc()
        else:
            print(f"smactl: {exc}", file=sys.stderr)
        return exit_code(exc)
