"""ILC of feed-forward profiles (smactl.study.ffwd): the engine on the model, a profile
from the model, the feedforward and learn commands' checks, learn on a device.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Short trajectories (a 3 s up and down, 5 s settle), so each model run is milliseconds.
"""

import signal
from dataclasses import replace

import numpy as np
import pytest
from cli_runner import smactl
from paced_sitl import paced_device
from smactl import cli
from smactl.device import api, session
from smactl.device.signals import STOP_SIGNALS
from smactl.sim import closed_loop
from smactl.sim.plant import RigParams
from smactl.study import ffwd
from smactl.wire.ffwd import Profile

MOVES = [(20.0, 25.0, 1.5), (25.0, 20.0, 1.5)]  # closed_loop's (from, to, seconds)
SETTLE_S = 5.0
GAINS = ffwd.FFWD_TDESMC


@pytest.fixture(scope="module")
def rig():
    """The model rig on MOVES with a short settle."""
    return ffwd.ModelRig(MOVES, RigParams.from_file(), "tdesmc", GAINS, settle_s=SETTLE_S)


def design(share=ffwd.GAIN_SHARE, clip=None):
    d = ffwd.default_design("tdesmc", GAINS, 2.0, share)
    return d if clip is None else replace(d, clip_a=clip)


def test_ilc_converges_on_the_model(rig):
    """Twelve updates on the short move take the true angle's RMS to 0.6 of the first
    run's or below, each update from the mean of two noise seeds. Mutations caught: the update's sign (f - L e), the lead
    applied the wrong way (e(t - lead)), the error taken as theta - theta_d, no Q-filter
    (the update passes the noise, which grows run by run)."""
    learner, stats = ffwd.learn_on_model(rig, design(), 12, seed=11, patience=None, repeats=2)
    assert learner.history[-1] <= 0.6 * learner.history[0], learner.history
    assert len(stats) == 12


def test_ilc_does_not_diverge_when_the_load_is_added(rig):
    """With the load added from the fifth update on, ILC on the changed plant never
    rises above the first run's error and ends at 0.7 of it or below; the profile stays
    within the clip. Mutation caught: no clip."""
    learner, _ = ffwd.learn_on_model(rig, design(clip=0.8), 12, seed=21, patience=None,
                                     load_after_run=4)
    h = learner.history
    assert max(h[4:]) <= h[0], h
    assert h[-1] <= 0.7 * h[0], h
    assert np.max(np.abs(learner.profile().amps)) <= 0.8 + 0.5 / 8192  # a knot rounds


def test_a_loaded_model_run_carries_the_load_from_the_settle(rig):
    """With load the wire carries the added load through the settle, as a loaded device's
    does: the law already holds it at the trajectory's start (more current, no dip),
    while a load step at tick 0 drops the angle by tenths of a degree. Mutations caught:
    the load applied as a step at tick 0, the load ignored."""
    unloaded, loaded = rig.run(None, 1), rig.run(None, 1, load=True)
    step = closed_loop.run("tdesmc", GAINS, MOVES, seed=1, settle_s=SETTLE_S,
                           load_change_tick=0)
    start = slice(0, 100)
    assert loaded["u"][0] > unloaded["u"][0] + 0.005  # held at the start with the load
    assert np.max(np.abs(loaded["error"][start] - unloaded["error"][start])) < 0.02
    assert np.max(step["error"][start] - unloaded["error"][start]) > 0.2  # a step's dip


def test_the_integral_term_sums_the_error_with_its_leak():
    """A constant error e gives the P-type update L e at every tick and the PI-type one
    L (e + e tau (1 - exp(-t / tau)) / T_I), tau the leak: the leaky integral divided by
    T_I. Mutations caught: no leak (a plain sum), T_I multiplied, the tick's 1 ms
    missing, the integral left out."""
    error = np.full(40_000, 0.1)
    t = np.array([10_000, 20_000, 30_000])
    pi = ffwd.Design(1.0, 0, 200.0, integral_s=2.0)
    tau = ffwd.INTEGRAL_LEAK_S
    expect = 0.1 + 0.1 * tau * (1 - np.exp(-t / 1000 / tau)) / 2.0
    assert np.allclose(ffwd.update(np.zeros(error.size), error, pi)[t], expect, rtol=0.01)
    p_type = replace(pi, integral_s=0.0)
    assert np.allclose(ffwd.update(np.zeros(error.size), error, p_type)[t], 0.1, rtol=0.01)


def test_the_pi_type_update_learns_the_slow_error_the_p_type_leaves():
    """On the low trajectory (60 s) the TDE takes a lasting profile back within about two
    seconds, so the P-type update hardly moves the slow error; the default (PI-type)
    design takes run 10 to 0.6 of run 1 or below and at most 0.75 of where the P-type
    ends. Mutation caught: the integral term left out of the update (or of the default)."""
    low = ffwd.ModelRig("low", RigParams.from_file(), "tdesmc", GAINS)
    pi = ffwd.default_design("tdesmc", GAINS, low.i_max())
    histories = [ffwd.learn_on_model(low, d, 10, seed=1, patience=None)[0].history
                 for d in (pi, replace(pi, integral_s=0.0))]
    (pi_h, p_h) = histories
    assert pi.integral_s > 0
    assert pi_h[-1] <= 0.6 * pi_h[0], pi_h
    assert pi_h[-1] <= 0.75 * p_h[-1], (pi_h, p_h)


class _Params:
    def __init__(self, values):
        self.values = values

    def get(self, name):
        return self.values[name]


class _Device:
    """What device_design reads: dev.params.get."""

    def __init__(self, **values):
        self.params = _Params(values)


def test_the_learning_design_follows_the_device_and_its_plant_model(monkeypatch):
    """Without a plant: L the default share of the device's own K_P, the clip its i_max
    less the margin. With one: choose_design on that plant, the trajectory, the device's
    law gains and i_max. Mutations caught: the plant ignored, the firmware's gains used
    instead of the device's, the clip from the model's i_max."""
    dev = _Device(law="tdesmc", lambda1=20.0, lambda2=0.5, k=1.5, mbar=0.0004,
                  est_delay=8, i_max=1.5)
    gains = {"lambda1": 20.0, "lambda2": 0.5, "k": 1.5, "mbar": 0.0004, "delay": 8}
    d, what = ffwd.device_design(dev)
    assert d == ffwd.default_design("tdesmc", gains, 1.5) and "mbar 0.0004" in what
    assert d.clip_a == pytest.approx(1.5 - ffwd.CLIP_MARGIN_A)
    plant, seen = RigParams.from_file(), []

    def choose(rig):
        seen.append(rig)
        return ffwd.default_design(rig.law, rig.gains, rig.i_max(), 0.15), []

    monkeypatch.setattr(ffwd, "choose_design", choose)
    d, what = ffwd.device_design(dev, plant, "mid")
    (rig,) = seen
    assert rig.params is plant and rig.trajectory == "mid" and rig.law == "tdesmc"
    assert {k: rig.gains[k] for k in gains} == gains and rig.i_max() == 1.5
    assert d == ffwd.default_design("tdesmc", rig.gains, 1.5, 0.15) and "plant model" in what


def test_the_clip_holds_against_any_error():
    """An error that asks for far more current than the clip gets exactly the clip, both
    signs. Mutation caught: the clip applied before the Q-filter (its ringing then
    exceeds it), or not at all."""
    d = ffwd.Design(gain=10.0, lead_ticks=5, cutoff_hz=2.0, clip_a=1.5)
    error = np.concatenate([np.full(500, 5.0), np.full(500, -5.0)])
    out = ffwd.update(np.zeros(1000), error, d)
    assert np.max(out) == pytest.approx(1.5) and np.min(out) == pytest.approx(-1.5)
    assert np.all(np.abs(out) <= 1.5)


def test_the_update_leads_by_the_lead():
    """The update to an error impulse at tick 600 peaks lead ticks earlier (the Q-filter
    has no phase). Mutations caught: the shift in the other direction, a causal
    (one-way) Q-filter, which delays the peak."""
    d = ffwd.Design(gain=1.0, lead_ticks=40, cutoff_hz=5.0)
    error = np.zeros(2000)
    error[600] = 1.0
    out = ffwd.update(np.zeros(2000), error, d)
    assert int(np.argmax(out)) == 560


def test_the_learner_keeps_the_best_and_stops_when_it_stops_improving():
    """Runs that do not better the best by 2 % count towards the patience; the best
    run's profile is kept, not the last. Mutations caught: the best replaced by any run,
    the patience counter not reset by an improvement, stop one run late."""
    d = ffwd.Design(gain=0.1, lead_ticks=0, cutoff_hz=1.0)
    learner = ffwd.Learner(d, 320, patience=2)
    rng = np.random.default_rng(1)
    figures = [1.0, 0.5, 0.495, 0.3, 0.4, 0.3]
    profiles = []
    for k, rms in enumerate(figures):
        profiles.append(learner.profile())
        learner.record(rng.normal(0.0, 1.0, 320), rms=rms)
        assert learner.done == (k == len(figures) - 1), k
    assert learner.best_run == 3
    assert learner.best() == profiles[3]


def test_a_run_much_worse_than_the_best_learns_from_the_best_with_less_gain():
    """After a run over 1.1 times the best RMS, the next profile is the update of the
    best run's profile and error at half the gain; the gain is not halved below a
    quarter, and a run that improves restores it. Mutations caught: the bad run learned
    from, the gain not halved, no floor, the gain kept low after an improvement."""
    d = ffwd.Design(gain=0.2, lead_ticks=3, cutoff_hz=5.0)
    learner = ffwd.Learner(d, 320, patience=10)
    rng = np.random.default_rng(2)
    good = rng.normal(0.0, 1.0, 320)
    learner.record(good, rms=1.0)
    best = learner.best().at_ticks(320)
    scale = 1.0
    for _bad in range(4):
        learner.record(rng.normal(0.0, 3.0, 320), rms=2.0)
        scale = max(scale / 2, 0.25)
        expected = ffwd.update(best, good, ffwd.Design(0.2 * scale, 3, 5.0))
        assert np.array_equal(learner.played(), ffwd.profile_of(expected).at_ticks(320))
    better = rng.normal(0.0, 1.0, 320)
    before = learner.played()
    learner.record(better, rms=0.5)
    expected = ffwd.update(before, better, d)
    assert np.array_equal(learner.played(), ffwd.profile_of(expected).at_ticks(320))


def test_a_model_profile_improves_the_shipped_rig(rig):
    """model_profile on the shipped model (its own noise seeds) played on seed 1 beats
    the same law without it. Mutation caught: model_profile returning the first
    (zero) profile, not the best."""
    profile, report = ffwd.model_profile(rig, runs=8, seed=31)
    with_profile = rig.run(profile, 1)["rms"]
    without = rig.run(None, 1)["rms"]
    assert with_profile < 0.7 * without, (with_profile, without, report["rms_per_run"])


@pytest.mark.slow
def test_learn_on_a_device():
    """ILC through Device.run(ffwd=) on a lockstep SITL: three runs of the short move
    from no profile; each run's figure from its telemetry; the device played, tick for
    tick, the profile the learner made from the run before (its ffwd signal); max |u|
    within i_max. Mutations caught: the run's error read from the wrong ticks (the
    settle's: its RMS is then about 0), the learner's profile not sent (the runs play
    none), the learner's record of what played off by the settle."""
    moves = [(to, seconds) for _start, to, seconds in MOVES]
    seen, asked = [], []
    with paced_device(RigParams.from_file(), link_timeout_ms=0) as dev:
        dev.params.set("mbar", GAINS["mbar"])
        d, _law = ffwd.device_design(dev)
        learner = ffwd.Learner(d, 3000, patience=4)
        ffwd.learn_on_device(dev, moves, 3, d, SETTLE_S, learner=learner,
                             progress=lambda j, run: (seen.append(run),
                                                      asked.append(learner.played())))
    assert len(learner.history) == 3 == len(seen)
    assert all(0.05 < run.rms < 5.0 for run in seen), learner.history
    assert all(run.max_u <= 2.0 for run in seen)
    assert seen[0].data.shape == (3000, len(ffwd.DEVICE_SIGNALS))
    assert np.all(seen[0].data[:, 3] == 0)  # the first run plays no profile
    for k in (1, 2):
        assert np.any(asked[k - 1] != 0)
        assert np.array_equal(seen[k].data[:, 3], asked[k - 1]), k


@pytest.mark.parametrize("args, code, text", [
    (["feedforward", "fast", "--out", "{tmp}/p.csv"], 2, "invalid choice"),
    (["feedforward", "mid"], 2, "--out"),
    (["feedforward", "mid", "--out", "{tmp}/p.csv", "--runs", "0"], 2, "--runs"),
    (["feedforward", "mid", "--out", "{tmp}/p.csv", "--mbar", "0.01"], 2, "--mbar"),
    (["feedforward", "mid", "--out", "{tmp}/p.csv", "--mbar", "nan"], 2, "--mbar"),
    (["feedforward", "mid", "--out", "{tmp}/p.csv", "--law", "pid", "--mbar", "0.001"], 2,
     "not the PID's"),
    (["feedforward", "mid", "--out", "{tmp}/none/p.csv"], 12, "cannot create"),
    (["feedforward", "mid", "--out", "{tmp}"], 12, "is a directory"),
    (["feedforward", "mid", "--out", "{tmp}/p.csv", "--plant", "{tmp}/missing.toml"], 12,
     "no such plant file"),
    (["feedforward", "mid", "--out", "{tmp}/p.csv", "--plant", "{tmp}/bad.toml"], 12,
     "not a TOML plant file"),
    (["-d", "sim", "learn", "mid", "--out", "{tmp}/p.csv"], 2, "--runs"),
    (["-d", "sim", "learn", "mid", "--runs", "0", "--out", "{tmp}/p.csv"], 2, "--runs"),
    (["-d", "sim", "learn", "mid", "--runs", "2", "--out", "{tmp}/p.csv", "--settle", "-1"],
     2, "--settle"),
    (["-d", "sim", "learn", "mid", "--runs", "2", "--out", "{tmp}/none/p.csv"], 12,
     "cannot create"),
    (["-d", "sim", "learn", "mid", "--runs", "2", "--out", "{tmp}/p.csv", "--start",
      "{tmp}/bad.csv"], 12, "bad.csv:2"),
    (["-d", "sim", "learn", "mid", "--runs", "2", "--out", "{tmp}/p.csv", "--start",
      "{tmp}/missing.csv"], 12, "missing.csv"),
    (["-d", "sim", "learn", "mid", "--runs", "2", "--out", "{tmp}/p.csv", "--plant",
      "{tmp}/bad.toml"], 12, "not a TOML plant file"),
])
def test_feedforward_and_learn_refuse_bad_arguments(tmp_path, capsys, monkeypatch, args, code,
                                                   text):
    """Every bad argument or file: one line naming it, its documented exit code, no
    output file, and for learn no device opened (it is found before). In process, as
    the CLI's main. Mutations caught: --out checked only after the model ran, the start
    profile or the plant loaded after the device opened, PlantFileError not mapped to 12."""
    monkeypatch.setattr(session, "connect", lambda *a, **k: pytest.fail("device opened"))
    (tmp_path / "bad.toml").write_text("[plant\n")
    (tmp_path / "bad.csv").write_text("t,current\n0.000,7.5\n")
    saved = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}
    try:
        got = cli.main([a.replace("{tmp}", str(tmp_path)) for a in args])
    except SystemExit as exc:  # argparse's usage errors
        got = exc.code
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)
    err = capsys.readouterr().err.strip().splitlines()
    assert got == code, err
    assert len(err) == 1 and text in err[0], err
    assert not (tmp_path / "p.csv").exists()


@pytest.mark.slow
def test_the_learn_command_on_the_simulator(tmp_path):
    """`smactl -d sim learn high --runs 2`: one line per run with RMS and max |u|, the
    best line, a profile file that loads and is nonzero. Mutation caught: the best
    profile not written (the zero start written instead)."""
    out = tmp_path / "p.csv"
    r = smactl("-d", "sim", "learn", "high", "--runs", "2", "--settle", "1", "--out",
               str(out), timeout=120)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert [line.split(":")[0] for line in lines[:2]] == ["run  1", "run  2"]
    assert "max |u|" in lines[0] and lines[-1].startswith("best: run ")
    profile = Profile.load(out)
    assert profile.ticks >= 6000 and np.any(profile.knots != 0)


@pytest.mark.slow
def test_an_i2t_fault_stops_learning_with_the_device_stopped():
    """With an i2t budget the first run exceeds, learning ends by DeviceFaultError in
    that run (started from a profile, so the switch was on), the device is in FAULT (no
    current) and the profile switch is off again. Mutation caught: a fault swallowed
    (learning ends quietly with what it has)."""
    moves = [(to, seconds) for _start, to, seconds in MOVES]
    start = Profile.from_amps(np.full(200, 0.2))
    with paced_device(RigParams.from_file(), link_timeout_ms=0, i2t_continuous=0.8,
                      i2t_limit=0.5) as dev:
        d, _law = ffwd.device_design(dev)
        runs = []
        with pytest.raises(api.DeviceFaultError, match="i2t"):
            ffwd.learn_on_device(dev, moves, 3, d, SETTLE_S, start, patience=None,
                                 progress=lambda j, run: runs.append(run))
        status = dev.status()
        assert status["state"] == "fault" and not runs
        assert dev.params.get("ffwd") == "off"
