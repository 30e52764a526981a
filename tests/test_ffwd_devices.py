"""Feed-forward through every device path: the SITL and the S626 bridge bit-exact with
closed_loop.run(ffwd=), the host's Device.run/stream loading the profile for one run and
putting the switch back on every path, and the CLI's --ffwd checked before the device.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import signal

import numpy as np
import pytest
from cli_runner import one_line, smactl, start_logged
from paced_sitl import paced_device
from smactl.device import api
from smactl.sim import closed_loop, s626
from smactl.sim.plant import RigParams
from smactl.sim.sitl import Sitl
from smactl.study import via_sitl
from smactl.wire import codec as p
from smactl.wire.ffwd import Profile

RUNNING = p.STATES.index("running")
SIGNALS = ("theta_d", "u", "state", "mode", "ffwd")
MOVES = [(25.0, 0.4), (20.0, 0.4)]  # a short up and down from the preset's 20 deg


SETTLE_S = 3.0  # a short settle: the runs are compared tick for tick, a longer one adds nothing


def model_like_profile(law: str) -> Profile:
    """Half the current the law drew on the high-speed run without a profile: a profile
    of the right shape and size, so that the run with it differs from the run without."""
    ref = closed_loop.run(law, closed_loop.DEFAULT_GAINS[law], "high", seed=1)
    return Profile.from_ticks(0.5 * np.asarray(ref["u"]), 16)


@pytest.mark.slow
@pytest.mark.parametrize("law", ["tdesmc", "lsmc", "pid"])
def test_the_sitl_plays_the_profile_as_the_in_process_loop(law):
    """Every tick of the high-speed run with a profile is identical through the SITL
    (app, protocol, pty) and in process, and differs from the run without it. Mutations
    caught: via_sitl loading the profile without the settle as hold_ticks (the profile
    then plays a settle early), control.c not passing ffwd to this law."""
    gains = closed_loop.DEFAULT_GAINS[law]
    profile = model_like_profile(law)
    wire = via_sitl.run(law, gains, "high", seed=1, settle_s=SETTLE_S, ffwd=profile)
    local = closed_loop.run(law, gains, "high", seed=1, settle_s=SETTLE_S, ffwd=profile)
    for key in via_sitl.COMPARED:
        assert np.array_equal(wire[key], local[key]), key
    plain = closed_loop.run(law, gains, "high", seed=1, settle_s=SETTLE_S)
    assert not np.array_equal(local["u"], plain["u"])


@pytest.mark.slow
def test_the_s626_bridge_plays_the_profile_as_the_in_process_loop():
    """The same through the S626 port over its comedilib double (the bridge's own build
    of the app). Mutation caught: the player's hold_ticks ignored, in that build."""
    gains = closed_loop.DEFAULT_GAINS["tdesmc"]
    profile = model_like_profile("tdesmc")
    wire = via_sitl.run("tdesmc", gains, "high", seed=1, start=s626.over_plant,
                        settle_s=SETTLE_S, ffwd=profile)
    local = closed_loop.run("tdesmc", gains, "high", seed=1, settle_s=SETTLE_S, ffwd=profile)
    for key in via_sitl.COMPARED:
        assert np.array_equal(wire[key], local[key]), key


class Recorder:
    """Every telemetry record of a device, by tick."""

    def __init__(self, dev: api.Device):
        self.by_tick: dict[int, p.Telemetry] = {}
        dev.subscribe(self.put)

    def put(self, t: p.Telemetry) -> None:
        self.by_tick[t.tick] = t


@pytest.fixture
def paced():
    with paced_device(RigParams.from_file(), link_timeout_ms=0) as dev:
        dev.start_telemetry(SIGNALS, 1)
        yield dev, Recorder(dev)


def test_run_plays_the_profile_in_step_and_switches_it_back_off(paced):
    """Device.run(ffwd=): the first knot while the start settles (in mode stream before
    its first setpoint: a hold plays no profile), then the profile from the trajectory's
    first tick, tick for tick; ffwd is off again afterwards. Mutations caught:
    _feedforward not switching ffwd on (nothing plays), the restore dropped (ffwd stays
    on), the settle left in mode hold (no first knot)."""
    dev, rec = paced
    profile = Profile.from_amps(np.linspace(0.1, 0.6, 60), 16)
    r = dev.run(MOVES, settle_s=0.3, ffwd=profile)
    assert dev.params.get("ffwd") == "off"
    window = [rec.by_tick[api.tick_add(r.start_tick, k)] for k in range(r.ticks)]
    assert [t.raw["ffwd"] for t in window] == profile.at_ticks_q16(r.ticks).tolist()
    settling = [t for t in rec.by_tick.values()
                if t.raw["state"] == RUNNING and api.ticks_until(t.tick, r.start_tick) > 0
                and t.raw["mode"] == p.PARAMS["mode"].values.index("stream")]
    assert settling and {t.raw["ffwd"] for t in settling} == {int(profile.knots[0]) * 8}


@pytest.fixture
def realtime():
    """A real-time SITL's Device (a stream's flow control keeps pace with its clock)."""
    with Sitl("--realtime") as sitl, api.connect(sitl.uart) as dev:
        dev.start_telemetry(SIGNALS, 1)
        yield dev, Recorder(dev)


def test_stream_plays_the_profile_from_the_first_setpoint(realtime):
    """Device.stream(ffwd=): the first knot while the first setpoint settles, then the
    profile from the first setpoint's tick, ffwd off after. Mutations caught: stream()
    not passing its profile on (nothing plays), the settle in mode hold (no first knot
    but for the stream's lead)."""
    dev, rec = realtime
    profile = Profile.from_amps(np.linspace(0.6, 0.2, 40), 16)
    angles = list(20.0 + 2.0 * np.sin(np.linspace(0, np.pi, 700)))
    r = dev.stream(angles, settle_s=0.2, ffwd=profile)
    assert dev.params.get("ffwd") == "off"
    window = [rec.by_tick[api.tick_add(r.start_tick, k)] for k in range(r.ticks)]
    assert [t.raw["ffwd"] for t in window] == profile.at_ticks_q16(r.ticks).tolist()
    settling = [t.raw["ffwd"] for t in rec.by_tick.values()
                if t.raw["state"] == RUNNING and api.ticks_until(t.tick, r.start_tick) > 0]
    assert settling.count(int(profile.knots[0]) * 8) > 150  # 0.2 s settle + 0.1 s lead


def test_a_run_without_a_profile_plays_none_and_leaves_the_switch_as_found(paced):
    """A device left with ffwd on and a profile loaded: run() without one plays nothing,
    and puts ffwd back on. Mutation caught: _feedforward not switching a left-on profile
    off (it plays in the run)."""
    dev, rec = paced
    api.load_profile(dev.link, Profile.from_amps([0.4, 0.5], 16))
    dev.params.set("ffwd", "on")
    r = dev.run(MOVES, settle_s=0.2)
    assert dev.params.get("ffwd") == "on"
    window = [rec.by_tick[api.tick_add(r.start_tick, k)] for k in range(r.ticks)]
    assert {t.raw["ffwd"] for t in window} == {0}


def test_a_cancelled_run_leaves_the_switch_off_and_the_gains_as_found(paced):
    """cancel() (the CLI's SIGINT) mid-trajectory of a profile with its own m-bar:
    CancelledError, ffwd is off and the device's m-bar back. Mutations caught: the
    restore of ffwd or of the gains after the yield instead of in a finally."""
    dev, _ = paced
    mbar = dev.params.get("mbar")
    seen: list[int] = []

    def cancel_once_playing(t: p.Telemetry) -> None:
        if t.raw["mode"] == p.PARAMS["mode"].values.index("traj") and not seen:
            seen.append(t.tick)
            dev.cancel("test")

    dev.subscribe(cancel_once_playing)
    profile = Profile(Profile.from_amps([0.3, 0.4, 0.5], 16).knots, 16, "tdesmc",
                      {"mbar": mbar / 2})
    with pytest.raises(api.CancelledError):
        dev.run(MOVES, settle_s=0.2, ffwd=profile)
    dev.cancelled = None
    assert seen and dev.params.get("ffwd") == "off" and dev.params.get("mbar") == mbar


def test_an_i2t_fault_mid_run_stops_the_current_and_leaves_the_switch_off(paced):
    """The wire's i2t protection counts the profile: a 2 A profile on a small heat budget
    latches i2t during the run (DeviceFaultError), the current (and the profile's
    signal) is zero from that tick, and ffwd is off. Mutations caught: safety_i2t fed the
    law's output less the profile, SIG_FFWD not zeroed in the tick that faults."""
    dev, rec = paced
    dev.params.write({"law": "pid", "pid_kp": 0, "pid_ki": 0, "pid_kd": 0,
                      "i2t_continuous": 0.1, "i2t_limit": 0.2})
    with pytest.raises(api.DeviceFaultError, match="i2t"):
        dev.run(MOVES, settle_s=1.0, ffwd=Profile.from_amps([2.0] * 8, 16))
    assert dev.params.get("ffwd") == "off"
    fault = p.STATES.index("fault")
    ticks = sorted(rec.by_tick)
    first = next(k for k in ticks if rec.by_tick[k].raw["state"] == fault)
    assert {(rec.by_tick[k].raw["u"], rec.by_tick[k].raw["ffwd"])
            for k in ticks if k >= first} == {(0, 0)}
    assert max(t.values["u"] for t in rec.by_tick.values()) == 2.0


def test_the_law_and_the_profile_stay_within_i_max(paced):
    """The default law with a profile at the knots' limit (2 A) and i_max 1 A: the
    applied current never exceeds 1 A, and reaches it. Mutation caught: the output limit
    applied before the profile is added (tdesmc.c)."""
    dev, rec = paced
    dev.params.set("i_max", 1.0)
    dev.run(MOVES, settle_s=0.2, ffwd=Profile.from_amps([2.0] * 60, 16))
    assert max(t.values["u"] for t in rec.by_tick.values()) == 1.0


class RecordingLink:
    """A link that refuses nothing and records what was sent."""

    def __init__(self, kind: str):
        self.kind, self.sent, self.on_telemetry = kind, [], None

    def __getattr__(self, name):
        def record(*args, **kwargs):
            self.sent.append(name)
            raise AssertionError(f"{name} sent")
        return record


@pytest.mark.parametrize("kind, error", [("can", api.UnsupportedError), ("serial", TypeError)])
def test_refusals_come_before_anything_is_sent(kind, error):
    """Over CAN a run or stream with a profile is refused as trajectories are; a profile
    that is not a Profile is a TypeError; either before any command. Mutation caught: the
    profile's type checked only where it is loaded (after the hold has started)."""
    link = RecordingLink(kind)
    dev = api.Device(link)
    bad = None if kind == "can" else [0.1, 0.2]
    profile = Profile.from_amps([0.1], 16) if bad is None else bad
    with pytest.raises(error):
        dev.run("high", ffwd=profile)
    with pytest.raises(error):
        dev.stream([20.0, 20.1], ffwd=profile)
    assert link.sent == []


@pytest.fixture(scope="module")
def profile_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("ffwd") / "profile.csv"
    Profile.from_amps(np.linspace(0.2, 0.5, 40), 16).save(path)
    return path


BAD_FILES = {
    "header": ("time,amps\n0,0.1\n", ":1: the header must be t,current"),
    "above_2A": ("t,current\n0,0.1\n0.016,2.5\n", ":3: current 2.5 A outside"),
    "spacing": ("t,current\n0,0.1\n0.01,0.2\n", ":3: t 0.01 s: knots lie 0.016 or 0.032"),
}


@pytest.mark.parametrize("command", ["run", "stream"])
@pytest.mark.parametrize("case", list(BAD_FILES))
def test_a_bad_profile_file_exits_12_before_the_device_is_opened(tmp_path, command, case):
    """A bad --ffwd file: one line naming FILE:LINE, exit 12 (docs/cli.md), and no device
    opened (the device path does not exist: opening it would exit 3). Mutation caught:
    the profile read inside the device session."""
    text, message = BAD_FILES[case]
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    stream_file = tmp_path / "stream.csv"
    stream_file.write_text("theta_d\n20\n20.1\n")
    target = "high" if command == "run" else str(stream_file)
    r = smactl("-d", str(tmp_path / "no-such-port"), command, target, "--ffwd", str(bad))
    assert r.returncode == 12
    assert message in one_line(r) and str(bad) in one_line(r)


@pytest.mark.slow
def test_cli_run_with_a_profile_and_sigint_leaves_the_switch_off(tmp_path, profile_csv):
    """`smactl run FILE --ffwd P.csv` on the SITL, stopped by SIGINT mid-run: exit 130 and
    the device's ffwd is off again (a second host reads it). Mutation caught: the restore
    of ffwd not in Device.run's finally (the signal's CancelledError skips it)."""
    moves = tmp_path / "moves.csv"
    moves.write_text("to_deg,seconds\n25,20\n20,20\n")
    log = tmp_path / "log.csv"
    with Sitl("--realtime") as sitl:
        proc = start_logged(["-d", sitl.uart, "run", str(moves), "--settle", "0.5",
                             "--ffwd", str(profile_csv), "--log", str(log)], log,
                            min_bytes=20000)
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
        assert proc.returncode == 130
        c = sitl.client()
        assert c.get("ffwd") == "off"


@pytest.mark.parametrize("command", ["run", "stream"])
def test_the_cli_passes_the_profile_file_on(tmp_path, monkeypatch, profile_csv, command,
                                            capsys):
    """`run ... --ffwd P.csv` and `stream ... --ffwd P.csv` hand the file's profile to
    Device.run / Device.stream (here recorded, on a real SITL session) and say so in
    their summary line. Mutations caught: the command reading the file but not passing it
    (ffwd=None), the summary line leaving the profile out."""
    from smactl import cli

    passed = []

    def recording(self, what, *args, ffwd=None, **kwargs):
        passed.append(ffwd)
        return api.RunResult(0, 1)

    monkeypatch.setattr(api.Device, command, recording)
    stream_file = tmp_path / "stream.csv"
    stream_file.write_text("theta_d\n20\n20.1\n")
    target = "high" if command == "run" else str(stream_file)
    with Sitl("--realtime") as sitl:
        assert cli.main(["-d", sitl.uart, command, target, "--ffwd", str(profile_csv)]) == 0
    assert passed == [Profile.load(profile_csv)]
    assert capsys.readouterr().out.endswith(
        " from device tick 0 with a feed-forward profile of 40 knots every 16 ms\n")
