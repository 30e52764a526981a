"""A feed-forward profile carries the law and gains it was learned with: its CSV form
(strict, compatible with files without them), Device.run/stream refusing another law and
playing it with its gains for that run only, and the commands that write them.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import dataclasses
import signal

import numpy as np
import pytest
from cli_runner import one_line, smactl
from paced_sitl import paced_device
from smactl import cli
from smactl.device import api
from smactl.device.signals import STOP_SIGNALS
from smactl.sim import closed_loop
from smactl.sim.plant import RigParams
from smactl.sim.sitl import Sitl
from smactl.study import ffwd as study
from smactl.study import via_sitl
from smactl.wire import codec as p
from smactl.wire.errors import BadInputError
from smactl.wire.ffwd import LAW_GAINS, Profile

MOVES = [(25.0, 0.4), (20.0, 0.4)]
HALF_MBAR = 0.000435316
KNOTS = Profile.from_amps(np.linspace(0.1, 0.4, 30), 16)
HALVED = dataclasses.replace(KNOTS, law="tdesmc", gains={"mbar": HALF_MBAR, "k": 1.5})


def test_a_profile_with_law_and_gains_round_trips_through_its_file(tmp_path):
    """save then load gives the same profile, law and gains (to the last bit of each
    value), written as `# law=` and `# NAME=VALUE` lines before the header. Mutations
    caught: to_csv leaving the metadata out, load dropping it, a gain written with
    rounding (:g)."""
    odd = dataclasses.replace(HALVED, gains={"mbar": 0.00043531574512345678, "k": 1 / 3})
    path = tmp_path / "p.csv"
    odd.save(path)
    lines = path.read_text().splitlines()
    assert lines[:4] == ["# law=tdesmc", f"# mbar={odd.gains['mbar']!r}", f"# k={1 / 3!r}",
                         "t,current"]
    back = Profile.load(path)
    assert back == odd and back.law == "tdesmc" and dict(back.gains) == dict(odd.gains)
    assert back != KNOTS  # the metadata is part of the value


def test_an_old_file_loads_as_before(tmp_path):
    """A file without metadata, with a free comment before the header and a KEY=VALUE
    comment after it: loads with no law and no gains, the knots as written; a `# law=`
    after the header is a comment (not a second law). Mutations caught: a plain comment
    taken as a key (unknown key), comments after the header read as metadata (law given
    twice)."""
    path = tmp_path / "old.csv"
    path.write_text("# learned on the rig, 25 Dec\nt,current\n0.000,0.25\n# mbar=1\n"
                    "0.016,0.5\n")
    profile = Profile.load(path)
    assert profile.law is None and dict(profile.gains) == {}
    assert profile == Profile.from_amps([0.25, 0.5], 16)
    path.write_text("# law=tdesmc\nt,current\n# law=pid\n0.000,0.25\n")
    assert Profile.load(path).law == "tdesmc"


BAD_METADATA = {
    # case: (lines before the header, the line named, text in the message)
    "unknown_key": ("# law=tdesmc\n# zeta=1\n", 2, "unknown key 'zeta'"),
    "not_a_gain_param": ("# law=tdesmc\n# i_max=1\n", 2, "unknown key 'i_max'"),
    "duplicate_key": ("# law=tdesmc\n# mbar=0.0004\n# mbar=0.0005\n", 3, "mbar given twice"),
    "duplicate_law": ("# law=tdesmc\n# law=tdesmc\n", 2, "law given twice"),
    "non_finite": ("# law=tdesmc\n# mbar=inf\n", 2, "mbar 'inf' is not a finite number"),
    "nan": ("# law=tdesmc\n# k=nan\n", 2, "k 'nan' is not a finite number"),
    "non_numeric": ("# law=tdesmc\n# mbar=half\n", 2, "mbar 'half' is not a finite number"),
    "loose_number": ("# law=tdesmc\n# k=1_000\n", 2, "k '1_000' is not a finite number"),
    "no_such_law": ("# law=mpc\n", 1, "law 'mpc' is not one of tdesmc|lsmc|pid"),
    "above_range": ("# law=tdesmc\n# mbar=0.002\n", 2, "mbar = 0.002 outside [0, 0.00195]"),
    "below_range": ("# law=pid\n# pid_kp=-1\n", 2, "pid_kp = -1 outside [0, 1000]"),
    "other_laws_gain": ("# law=pid\n# mbar=0.0004\n", 2, "mbar is not a gain of pid"),
    "gain_without_law": ("# mbar=0.0004\n", 1, "mbar needs a `# law=...` line"),
}


@pytest.mark.parametrize("case", list(BAD_METADATA))
def test_bad_metadata_is_refused_naming_its_line(tmp_path, case):
    """Each broken rule: BadInputError `FILE:LINE: ...` naming the line. The mutation
    each catches is its rule dropped from Profile.load (_metadata, _metadata_line,
    check_law, check_gain)."""
    head, line, text = BAD_METADATA[case]
    path = tmp_path / "bad.csv"
    path.write_text(head + "t,current\n0.000,0.25\n0.016,0.5\n")
    with pytest.raises(BadInputError) as exc:
        Profile.load(path)
    assert str(exc.value).startswith(f"{path}:{line}: ") and text in str(exc.value)


@pytest.mark.parametrize("case", ["unknown_key", "no_such_law", "above_range"])
def test_a_bad_metadata_line_exits_12_before_the_device_is_opened(tmp_path, case):
    """`run --ffwd` with a bad metadata line: one line, exit 12, no device opened (the
    path does not exist: opening it would exit 3). Mutation caught: the metadata checked
    only where Device.run reads it (after the device opened)."""
    head, line, text = BAD_METADATA[case]
    bad = tmp_path / "bad.csv"
    bad.write_text(head + "t,current\n0.000,0.25\n")
    r = smactl("-d", str(tmp_path / "no-such-port"), "run", "high", "--ffwd", str(bad))
    assert r.returncode == 12
    assert f"{bad}:{line}: " in one_line(r) and text in one_line(r)


def test_the_law_gains_are_the_parameters_firmware_params_sets():
    """LAW_GAINS[law] is every runtime parameter via_sitl.firmware_params sets for the
    law but the law itself and the reference's ref_preview: the gains closed_loop's
    keys become on a device. Mutation caught: a gain left out of LAW_GAINS (e.g. the
    TDE-HTSMC's ivf_gain), or another law's added (hold_band to lsmc)."""
    params = RigParams.from_file()
    for law in LAW_GAINS:
        values = via_sitl.firmware_params(law, closed_loop.DEFAULT_GAINS[law], params)
        runtime = {n for n in values if p.PARAMS[n].runtime} - {"law", "ref_preview"}
        assert set(LAW_GAINS[law]) == runtime, law


def test_feedforward_writes_the_law_and_gains_it_computed_for(tmp_path, capsys):
    """`smactl feedforward high --runs 1`: the file carries law tdesmc and the model's
    gains as device parameters, m-bar halved among them; a profile for pid carries the
    PID's. Mutations caught: feedforward_main writing the profile without them, the
    device's defaults written instead of the model's m-bar."""
    out = tmp_path / "p.csv"
    assert cli.main(["feedforward", "high", "--runs", "1", "--out", str(out)]) == 0
    profile = Profile.load(out)
    assert profile.law == "tdesmc" and set(profile.gains) == set(LAW_GAINS["tdesmc"])
    assert profile.gains["mbar"] == study.FFWD_TDESMC["mbar"]
    assert profile.gains["lambda1"] == closed_loop.DEFAULT_TDESMC["lambda1"]
    assert cli.main(["feedforward", "high", "--runs", "1", "--law", "pid", "--out",
                     str(out)]) == 0
    pid = Profile.load(out)
    assert pid.law == "pid" and pid.gains["pid_kp"] == closed_loop.PAPER_PID["kp"]
    capsys.readouterr()


@pytest.fixture
def paced():
    with paced_device(RigParams.from_file(), link_timeout_ms=0) as dev:
        dev.start_telemetry(("state", "mode", "u", "ffwd"), 1)  # the plant's pace
        yield dev


def test_another_law_is_refused_with_the_device_unchanged(paced):
    """A profile learned with pid on a device running tdesmc: ProfileLawError (exit 10)
    from run and stream, every parameter and the state as they were, no profile loaded
    (a run without one, then ffwd on alone, plays nothing). Mutations caught: the law not
    compared (the run plays), the comparison after hold() (the device armed)."""
    dev = paced
    for_pid = dataclasses.replace(KNOTS, law="pid", gains={"pid_kp": 1.0})
    before = dev.params.export()
    with pytest.raises(api.ProfileLawError, match="learned with law pid; the device runs "
                                                  "tdesmc") as exc:
        dev.run(MOVES, settle_s=0.1, ffwd=for_pid)
    assert exc.value.exit_code == 10
    with pytest.raises(api.ProfileLawError):
        dev.stream([20.0, 20.1], settle_s=0.1, ffwd=for_pid)
    assert dev.params.export() == before
    assert dev.status()["state"] == "disarmed"
    assert dev.link.command("ffwd_append", offset=0, knots=[1])["count"] == 1  # still empty


def reading_inside(dev: api.Device, names) -> list:
    """Record the named parameters at every keepalive of a run (the host's waits)."""
    seen = []
    keepalive = dev.keepalive

    def recording(*args, **kwargs):
        seen.append({n: dev.params.get(n) for n in names})
        return keepalive(*args, **kwargs)

    dev.keepalive = recording
    return seen


def test_the_profiles_gains_play_for_the_run_and_are_put_back(paced):
    """Device.run with a profile of halved m-bar and another k: every wait of the run
    sees the profile's values (to the parameter's resolution), and after
    it the device's are back; the gains that already match are not written. Mutations
    caught: profile_gains_applied not writing the gains (the run sees the device's),
    the restore dropped (the profile's stay)."""
    dev = paced
    device = {n: dev.params.get(n) for n in ("mbar", "k", "lambda1")}
    same = dataclasses.replace(HALVED, gains={**HALVED.gains, "lambda1": device["lambda1"]})
    assert dev.profile_gain_changes(same) == {"mbar": (device["mbar"], HALF_MBAR),
                                              "k": (device["k"], 1.5)}
    seen = reading_inside(dev, device)
    dev.run(MOVES, settle_s=0.1, ffwd=same)
    assert seen and all(p.PARAMS["mbar"].to_raw(s["mbar"]) == p.PARAMS["mbar"].to_raw(
        HALF_MBAR) and s["k"] == 1.5 and s["lambda1"] == device["lambda1"] for s in seen)
    assert {n: dev.params.get(n) for n in device} == device


def test_a_stream_plays_with_the_profiles_gains_too():
    """Device.stream on a real-time SITL: the waits see the profile's m-bar, the device's
    is back after. Mutation caught: stream() without profile_gains_applied."""
    with Sitl("--realtime") as sitl, api.connect(sitl.uart) as dev:
        mbar = dev.params.get("mbar")
        seen = reading_inside(dev, ("mbar",))
        dev.stream([20.0 + 0.001 * k for k in range(300)], settle_s=0.1, ffwd=HALVED)
        assert seen and {p.PARAMS["mbar"].to_raw(s["mbar"]) for s in seen} == {
            p.PARAMS["mbar"].to_raw(HALF_MBAR)}
        assert dev.params.get("mbar") == mbar


def test_the_gains_are_put_back_after_a_fault(paced):
    """A fault latched mid-run (an estop while the trajectory plays): DeviceFaultError,
    the device in FAULT, and its m-bar and k back although it is faulted. Mutation
    caught: the restore after the yield instead of in a finally."""
    dev = paced
    device = {n: dev.params.get(n) for n in ("mbar", "k")}
    keepalive = dev.keepalive

    def estop_in_the_trajectory(*args, until=None, **kwargs):
        if until is not None:  # the wait for the trajectory's end
            dev.link.command("estop")
        return keepalive(*args, until=until, **kwargs)

    dev.keepalive = estop_in_the_trajectory
    with pytest.raises(api.DeviceFaultError, match="estop"):
        dev.run(MOVES, settle_s=0.1, ffwd=HALVED)
    assert dev.status()["state"] == "fault"
    assert {n: dev.params.get(n) for n in device} == device
    assert dev.params.get("ffwd") == "off"


def test_a_profile_without_metadata_writes_no_gain(paced):
    """A profile with neither law nor gains, whatever law the device runs: no change
    (the runs of test_ffwd_devices.py play such profiles as before). Mutation caught: a
    profile without a law compared with the device's law (ProfileLawError for every old
    file)."""
    dev = paced
    for law in LAW_GAINS:
        dev.params.set("law", law)
        assert dev.profile_gain_changes(KNOTS) == {}


@pytest.mark.parametrize("command", ["run", "stream"])
def test_the_cli_names_the_gains_it_plays_with(tmp_path, monkeypatch, capsys, command):
    """`run/stream --ffwd P.csv` of a profile with halved m-bar: one stderr line naming
    the law, m-bar's value and the device's; with the device's own gains, a line saying
    so. Mutation caught: the line left out, or naming the device's value as the one
    used."""
    monkeypatch.setattr(api.Device, command, lambda self, *a, **k: api.RunResult(0, 1))
    stream_file = tmp_path / "stream.csv"
    stream_file.write_text("theta_d\n20\n20.1\n")
    target = "high" if command == "run" else str(stream_file)
    path = tmp_path / "p.csv"
    with Sitl("--realtime") as sitl:
        device_mbar = p.PARAMS["mbar"].held_default
        dataclasses.replace(KNOTS, law="tdesmc", gains={"mbar": HALF_MBAR}).save(path)
        assert cli.main(["-d", sitl.uart, command, target, "--ffwd", str(path)]) == 0
        err = capsys.readouterr().err
        assert (f"the profile's tdesmc gains for this run: mbar = {HALF_MBAR:.9g} (the "
                f"device's {device_mbar:.9g}); put back after") in err.splitlines()
        dataclasses.replace(KNOTS, law="tdesmc", gains={"mbar": device_mbar}).save(path)
        assert cli.main(["-d", sitl.uart, command, target, "--ffwd", str(path)]) == 0
        assert "the profile's law (tdesmc) and gains are the device's" in \
            capsys.readouterr().err.splitlines()


def test_the_cli_exits_10_for_another_law(tmp_path):
    """`run --ffwd` of a pid profile on the SITL's tdesmc: exit 10, one line. Mutation
    caught: ProfileLawError without its exit code (1)."""
    path = tmp_path / "p.csv"
    dataclasses.replace(KNOTS, law="pid").save(path)
    with Sitl("--realtime") as sitl:
        r = smactl("-d", sitl.uart, "run", "high", "--ffwd", str(path))
    assert r.returncode == 10
    assert "learned with law pid; the device runs tdesmc" in one_line(r)


def test_learn_starts_with_the_start_profiles_gains_and_writes_those_it_used(tmp_path,
                                                                            monkeypatch):
    """`learn --start P0.csv` with halved m-bar on the SITL (learn_on_device recorded):
    it learns with the start's m-bar on the device (read during the learning), writes
    the law and every gain it ran with, and leaves the device's m-bar as it was.
    Mutations caught: learn not applying the start's gains (the design and the runs on
    the device's), the written profile without them, with_device_law reading after
    the restore (the device's m-bar written)."""
    start = tmp_path / "p0.csv"
    HALVED.save(start)
    out = tmp_path / "p.csv"
    seen = {}

    def recording(dev, *args, **kwargs):
        seen["mbar"] = dev.params.get("mbar")
        learner = study.Learner(study.Design(1.0, 20, 1.0), 1000)
        learner.record(np.full(1000, 0.1))
        return learner

    monkeypatch.setattr(study, "learn_on_device", recording)
    saved = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}
    try:
        with Sitl("--realtime") as sitl:
            device_mbar = p.PARAMS["mbar"].held_default
            assert cli.main(["-d", sitl.uart, "learn", "high", "--runs", "1", "--out",
                             str(out), "--start", str(start)]) == 0
            c = sitl.client()
            assert c.get("mbar") == device_mbar
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)
    assert p.PARAMS["mbar"].to_raw(seen["mbar"]) == p.PARAMS["mbar"].to_raw(HALF_MBAR)
    learned = Profile.load(out)
    assert learned.law == "tdesmc" and set(learned.gains) == set(LAW_GAINS["tdesmc"])
    assert p.PARAMS["mbar"].to_raw(learned.gains["mbar"]) == p.PARAMS["mbar"].to_raw(HALF_MBAR)
    assert learned.gains["k"] == 1.5
