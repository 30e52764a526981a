"""Feed-forward current profiles for on-board trajectories, learned by iterative learning control.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

One engine (Learner) for both paths: on the plant model in-process through
closed_loop.run(ffwd=) (model_profile, `smactl feedforward`), and on a device through
Device.run(ffwd=) (learn_on_device, `smactl -d DEV learn`). Each run j plays profile f_j
beside the feedback law, which always runs; from its error e_j = theta_d - theta the next
profile is a PI-type update with a zero-phase Q-filter (Bristow, Tharayil & Alleyne, IEEE
Control Systems 26(3), 2006):

    f_{j+1}(t) = clip(Q[f_j(t) + L (e_j(t + lead) + I[e_j](t + lead) / T_I)], -clip_a, clip_a)

Q is a Butterworth low-pass run forwards and backwards (scipy.signal.filtfilt: no phase),
L [A/deg] a share of the law's proportional gain near e = 0 (the profile's current meets
the law's feedback: the error's response to it is about 1/K_P of it), lead a few ticks of
the loop's delay. I is a leaky running integral [deg s]: the TDE takes a lasting profile
step back within a second or two, so the error answers the profile like a high-pass with
that washout time, and the integral term with T_I near it is that high-pass's inverse
(T_I = 0: the P-type update). The law's output limit clamps the sum to [0, i_max]; the
clip keeps the profile itself within i_max less a margin. docs/feedforward.md says why and
how well.
"""

from __future__ import annotations

import copy
import itertools
import math
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.signal import butter, filtfilt, lfilter

from smactl.sim import closed_loop
from smactl.sim.plant import RigParams
from smactl.wire.ffwd import CAPACITY, KNOT_MAX_A, LAW_GAINS, Profile
from smactl.wire.fixedpoint import CTRL_RATE_HZ

KNOT_TICKS = 16
Q_ORDER = 2
CLIP_MARGIN_A = 0.1
# The learning gain as a share of the law's proportional gain, the lead, the Q-filter's
# cutoff and the integral time: the defaults, and the candidates choose_design tries.
GAIN_SHARE, LEAD_S, CUTOFF_HZ, INTEGRAL_S = 0.25, 0.1, 1.0, 1.0
GAIN_SHARES = (0.15, 0.25, 0.5)
LEADS_S = (0.02, 0.1)
CUTOFFS_HZ = (0.5, 1.0, 2.0)
INTEGRALS_S = (0.0, 1.0, 2.0)
# The integral term forgets with this time constant: a profile the TDE would cancel
# anyway is not summed up over a long run.
INTEGRAL_LEAK_S = 30.0
DESIGN_RUNS = 6        # runs of each candidate design on the model
# Stopping rule: a run improves when its RMS is below (1 - MIN_IMPROVEMENT) times the
# best so far; learning stops after PATIENCE runs in a row that do not.
PATIENCE, MIN_IMPROVEMENT = 3, 0.02
# The step-size safeguard: a run more than ROLLBACK times the best RMS learns from the best
# run instead (its profile and error) with the gain halved, down to GAIN_FLOOR of the
# design's; a run that improves restores the full gain. With the load added, plain P-ILC
# winds the profile up where the law cancels it (docs/feedforward.md).
ROLLBACK, GAIN_FLOOR = 1.1, 0.25
# The model's budget (seconds in-process): MODEL_RUNS updates, each from the mean error of
# MODEL_REPEATS runs on other noise seeds (a profile that is good on average, not on one
# seed's stick-slip), and its patience: a model run costs nothing, so noise may be waited out.
MODEL_RUNS, MODEL_REPEATS, MODEL_PATIENCE = 30, 3, 8
# Without the safeguard every model update takes the full step: a smaller share of K_P.
MODEL_GAIN_SHARE = 0.15
MODEL_SEED = 101       # model runs use seeds from here: seed 1 stays the evaluation's
# The feed-forward law (docs/feedforward.md): the default TDE-HTSMC with m-bar halved.
# With the profile carrying the current the feedback needs less gain, and the halved
# one hunts less in stick-slip; without a profile it is worse than the default.
FFWD_TDESMC = {**closed_loop.DEFAULT_TDESMC,
               "mbar": closed_loop.DEFAULT_TDESMC["mbar"] / 2}


def proportional_gain(law: str, gains: Mapping[str, float] | None = None) -> float:
    """The law's proportional gain near e = 0 [A/deg] (docs/control.md): the PID's kp; for
    the TDE laws (lambda1 k + lambda2) m-bar / (n L), k = 1 for the linear SMC."""
    g = {**closed_loop.DEFAULT_GAINS[law], **(gains or {})}
    if law == "pid":
        return float(g["kp"])
    k = float(g["k"]) if law == "tdesmc" else 1.0
    return (float(g["lambda1"]) * k + float(g["lambda2"])) * float(g["mbar"]) \
        * CTRL_RATE_HZ / float(g["delay"])


@dataclass(frozen=True)
class Design:
    """The update's parameters: L [A/deg], lead [ticks], Q's cutoff [Hz], the clip [A],
    the integral time T_I [s] (0: P-type)."""

    gain: float
    lead_ticks: int
    cutoff_hz: float
    clip_a: float = KNOT_MAX_A - CLIP_MARGIN_A
    knot_ticks: int = KNOT_TICKS
    integral_s: float = 0.0

    def __post_init__(self):
        if not (math.isfinite(self.gain) and self.gain > 0):
            raise ValueError(f"learning gain {self.gain!r} must be a positive number")
        if not 0 <= self.lead_ticks <= CTRL_RATE_HZ:
            raise ValueError(f"lead {self.lead_ticks!r} ticks outside [0, {CTRL_RATE_HZ}]")
        if not 0 < self.cutoff_hz < CTRL_RATE_HZ / 2:
            raise ValueError(f"Q cutoff {self.cutoff_hz!r} Hz outside (0, {CTRL_RATE_HZ / 2:g})")
        if not 0 < self.clip_a <= KNOT_MAX_A:
            raise ValueError(f"clip {self.clip_a!r} A outside (0, {KNOT_MAX_A:g}]")
        if not (math.isfinite(self.integral_s) and self.integral_s >= 0):
            raise ValueError(f"integral time {self.integral_s!r} s must be 0 or positive")

    def describe(self) -> str:
        integral = (f"T_I {self.integral_s:g} s (leak {INTEGRAL_LEAK_S:g} s)"
                    if self.integral_s else "no integral term")
        return (f"L {self.gain:.3g} A/deg, {integral}, lead {self.lead_ticks} ticks, "
                f"Q {self.cutoff_hz:g} Hz (Butterworth order {Q_ORDER}, zero-phase), "
                f"clip +-{self.clip_a:g} A")


def default_design(law: str, gains: Mapping[str, float] | None, i_max: float,
                   gain_share: float = GAIN_SHARE, lead_s: float = LEAD_S,
                   cutoff_hz: float = CUTOFF_HZ, integral_s: float = INTEGRAL_S) -> Design:
    """A design from the law alone: L a share of its proportional gain."""
    return Design(gain_share * proportional_gain(law, gains), round(lead_s * CTRL_RATE_HZ),
                  cutoff_hz, max(min(i_max, KNOT_MAX_A) - CLIP_MARGIN_A, CLIP_MARGIN_A),
                  integral_s=integral_s)


def q_filter(x: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """The zero-phase Q-filter: Butterworth of Q_ORDER forwards and backwards."""
    b, a = butter(Q_ORDER, cutoff_hz / (CTRL_RATE_HZ / 2))
    return filtfilt(b, a, x, padtype="odd", padlen=min(x.size - 1, 3 * max(a.size, b.size)))


def leaky_integral(x: np.ndarray, leak_s: float = INTEGRAL_LEAK_S) -> np.ndarray:
    """The running integral of x per tick [x s], forgetting with time constant leak_s."""
    dt = 1.0 / CTRL_RATE_HZ
    return lfilter([dt], [1.0, -math.exp(-dt / leak_s)], x)


def update(profile: np.ndarray, error: np.ndarray, design: Design) -> np.ndarray:
    """The next per-tick profile [A] from this one and its run's error [deg]."""
    lead = min(design.lead_ticks, error.size - 1)
    ahead = np.concatenate([error[lead:], np.full(lead, error[-1])])
    if design.integral_s:
        ahead = ahead + leaky_integral(ahead) / design.integral_s
    return np.clip(q_filter(profile + design.gain * ahead, design.cutoff_hz),
                   -design.clip_a, design.clip_a)


def profile_of(amps_per_tick: np.ndarray, knot_ticks: int = KNOT_TICKS) -> Profile:
    """The played form of a per-tick profile: its knots, one per knot_ticks ticks."""
    return Profile.from_ticks(np.clip(amps_per_tick, -KNOT_MAX_A, KNOT_MAX_A), knot_ticks)


def check_ticks(ticks: int, knot_ticks: int = KNOT_TICKS) -> None:
    """A trajectory a profile can cover: at most CAPACITY knots."""
    if ticks > CAPACITY * knot_ticks:
        raise ValueError(f"the trajectory has {ticks} ticks; a profile covers at most "
                         f"{CAPACITY * knot_ticks} ({CAPACITY} knots of {knot_ticks} ms)")


@dataclass
class Learner:
    """The ILC of one trajectory: profile() to play, record(error) after the run.

    history holds each run's RMS [deg] (the caller's figure, by default of the error it
    records); best is the profile with the lowest; done once PATIENCE runs in a row
    have not improved on it by MIN_IMPROVEMENT. A run worse than ROLLBACK times the best
    updates from the best run with a smaller gain (the safeguard above; rollback None
    turns it off)."""

    design: Design
    ticks: int
    start: np.ndarray | None = None
    patience: int = PATIENCE
    rollback: float | None = ROLLBACK
    history: list[float] = field(default_factory=list)
    max_u: list[float] = field(default_factory=list)

    def __post_init__(self):
        check_ticks(self.ticks, self.design.knot_ticks)
        if self.start is None:
            self._f = np.zeros(self.ticks)
        else:
            start = np.asarray(self.start, dtype=float)
            self._f = np.resize(start, self.ticks) if start.size else np.zeros(self.ticks)
            if start.size < self.ticks:
                self._f[start.size:] = start[-1]  # the last knot held, as played
        self.best_rms, self.best_run, self._best = math.inf, -1, self._f.copy()
        self._best_error: np.ndarray | None = None
        self._stale, self._gain_scale = 0, 1.0

    def profile(self) -> Profile:
        """The profile the next run plays."""
        return profile_of(self._f, self.design.knot_ticks)

    def played(self) -> np.ndarray:
        """The next run's profile per tick [A], as the firmware plays it."""
        return self.profile().at_ticks(self.ticks)

    def record(self, error: np.ndarray, rms: float | None = None,
               max_u: float | None = None) -> float:
        """The run of profile() ended with error [deg] per tick (theta_d - theta); its
        figure rms (default: of error). Prepares the next profile; returns the figure."""
        error = np.asarray(error, dtype=float)
        if error.shape != (self.ticks,) or not np.all(np.isfinite(error)):
            raise ValueError(f"a run's error is {self.ticks} finite values")
        figure = float(np.sqrt(np.mean(error ** 2))) if rms is None else float(rms)
        self.history.append(figure)
        self.max_u.append(math.nan if max_u is None else float(max_u))
        played = self.played()
        base, base_error = played, error
        if figure < (1.0 - MIN_IMPROVEMENT) * self.best_rms or not self.history[:-1]:
            self.best_rms, self.best_run, self._best = figure, len(self.history) - 1, played
            self._best_error, self._stale, self._gain_scale = error, 0, 1.0
        else:
            self._stale += 1
            if self.rollback is not None and figure > self.rollback * self.best_rms:
                base, base_error = self._best, self._best_error
                self._gain_scale = max(0.5 * self._gain_scale, GAIN_FLOOR)
        design = replace(self.design, gain=self.design.gain * self._gain_scale)
        self._f = update(base, base_error, design)
        return figure

    @property
    def done(self) -> bool:
        return self._stale >= self.patience

    def best(self) -> Profile:
        """The profile of the best run so far (a zero profile before any run)."""
        return profile_of(self._best, self.design.knot_ticks)


# --- on the plant model -------------------------------------------------------------

@dataclass(frozen=True)
class ModelRig:
    """A plant model and the law the profile is for, run by closed_loop.run."""

    trajectory: str | Sequence[tuple[float, float, float]]
    params: RigParams
    law: str = "tdesmc"
    gains: Mapping[str, float] | None = None
    settle_s: float = closed_loop.SETTLE_S

    def run(self, ffwd: Profile | None, seed: int, load: bool = False) -> dict:
        """One run; load: the wire carries the load test's added load from the settle
        on, as a device's wire does once it is loaded (not a load step at tick 0)."""
        params = self.params
        if load:
            params = copy.deepcopy(params)
            params.update(load=params.added_load())
        return closed_loop.run(self.law, self.gains, self.trajectory, seed=seed,
                               params=params, ffwd=ffwd, settle_s=self.settle_s)

    def ticks(self) -> int:
        return int(closed_loop.loop_config(self.law, self.gains, self.trajectory,
                                           self.params).ticks)

    def i_max(self) -> float:
        return float({**closed_loop.DEFAULT_GAINS[self.law], **(self.gains or {})}
                     .get("u_max", self.params.rig["vi_max"]))


def learn_on_model(rig: ModelRig, design: Design, runs: int, seed: int = MODEL_SEED,
                   load_after_run: int | None = None, start: np.ndarray | None = None,
                   patience: int | None = MODEL_PATIENCE, repeats: int = 1,
                   rollback: float | None = ROLLBACK,
                   progress: Callable[[int, dict], None] | None = None) -> tuple[Learner, list]:
    """ILC on the model: update j (from 0) from the mean error of `repeats` runs on noise
    seeds seed + repeats j.., with the added load from update load_after_run on; learns
    from the measured angle's error, as a device would, and counts the true angle's mean
    RMS; patience None runs them all; rollback as for Learner. Returns the learner and
    each update's mean (rms, max); progress(j, run) sees each update's first run."""
    learner = Learner(design, rig.ticks(), start, patience=patience or runs + 1,
                      rollback=rollback)
    stats = []
    for j in range(runs):
        load = load_after_run is not None and j >= load_after_run
        profile = learner.profile()
        results = [rig.run(profile, seed + repeats * j + i, load) for i in range(repeats)]
        error = np.mean([r["theta_ref"] - r["theta_meas"] for r in results], axis=0)
        rms = float(np.mean([r["rms"] for r in results]))
        learner.record(error, rms, max(float(np.max(r["u"])) for r in results))
        stats.append((rms, float(np.mean([r["max"] for r in results]))))
        if progress:
            progress(j, results[0])
        if learner.done:
            break
    return learner, stats


def choose_design(rig: ModelRig, runs: int = DESIGN_RUNS, seed: int = MODEL_SEED,
                  shares: Sequence[float] = GAIN_SHARES, leads_s: Sequence[float] = LEADS_S,
                  cutoffs_hz: Sequence[float] = CUTOFFS_HZ,
                  integrals_s: Sequence[float] = INTEGRALS_S) -> tuple[Design, list[dict]]:
    """The design with the lowest mean RMS over the last two of `runs` model runs, of
    every share x lead x cutoff x integral time; and each candidate's score."""
    scores = []
    for share, lead, cutoff, integral in itertools.product(shares, leads_s, cutoffs_hz,
                                                           integrals_s):
        design = default_design(rig.law, rig.gains, rig.i_max(), share, lead, cutoff, integral)
        learner, _ = learn_on_model(rig, design, runs, seed, patience=None)
        scores.append({"gain_share": share, "lead_s": lead, "cutoff_hz": cutoff,
                       "integral_s": integral, "design": design,
                       "score": float(np.mean(learner.history[-2:]))})
    best = min(scores, key=lambda s: s["score"])
    return best["design"], scores


def model_profile(rig: ModelRig, runs: int = MODEL_RUNS, design: Design | None = None,
                  seed: int = MODEL_SEED,
                  progress: Callable[[int, dict], None] | None = None) -> tuple[Profile, dict]:
    """The feed-forward profile for rig's trajectory and law from the model alone: ILC on
    the model (default_design for the law unless a design is given), MODEL_REPEATS runs
    an update, at most runs updates; the best update's profile. No safeguard: the model
    does not change, and the mean of MODEL_REPEATS runs is steady enough to take every
    step at the full gain (MODEL_GAIN_SHARE of K_P). The report has the design and the
    mean RMS per update."""
    design = design or default_design(rig.law, rig.gains, rig.i_max(), MODEL_GAIN_SHARE)
    learner, stats = learn_on_model(rig, design, runs, seed, repeats=MODEL_REPEATS,
                                    rollback=None, progress=progress)
    return learner.best(), {"design": design, "rms_per_run": learner.history,
                            "max_per_run": [m for _, m in stats], "best_run": learner.best_run,
                            "runs": len(learner.history)}


# --- on a device ----------------------------------------------------------------------

DEVICE_SIGNALS = ("theta_d", "theta_raw", "u", "ffwd")
RUN_ATTEMPTS = 3  # a run that lost over 1 % of its telemetry (a stalled host) is repeated


class LostTelemetryError(ValueError):
    """A run's telemetry has gaps beyond 1 %: its error cannot be learned from."""


class _RunRecorder:
    """DEVICE_SIGNALS per device tick while subscribed (the reader thread)."""

    def __init__(self):
        self.rows: dict[int, tuple[float, ...]] = {}

    def __call__(self, t) -> None:
        v = t.values
        if all(name in v for name in DEVICE_SIGNALS):  # not a record of the mask before
            self.rows[t.tick] = tuple(v[name] for name in DEVICE_SIGNALS)

    def run(self, begin: int, ticks: int) -> np.ndarray:
        """The run's rows (ticks x DEVICE_SIGNALS), a lost record filled from its
        neighbour; ValueError if more than 1 % were lost."""
        rows = [self.rows.get((begin + k) & 0xFFFFFFFF) for k in range(ticks)]
        lost = sum(r is None for r in rows)
        if lost > ticks // 100:
            raise LostTelemetryError(f"{lost} of {ticks} telemetry records lost")
        last = next(r for r in rows if r is not None)
        out = np.empty((ticks, len(DEVICE_SIGNALS)))
        for k, r in enumerate(rows):
            last = r if r is not None else last
            out[k] = last
        return out


@dataclass(frozen=True)
class DeviceRun:
    """One learning run on a device: its figures, where it played and what it recorded
    (per tick: theta_d, the measured angle, u and the profile's current, DEVICE_SIGNALS)."""

    rms: float
    max_u: float
    start_tick: int
    ticks: int
    data: np.ndarray


def learn_on_device(dev, trajectory: str, runs: int, design: Design, settle_s: float,
                    start: Profile | None = None, cancelled: Callable[[], bool] = lambda: False,
                    progress: Callable[[int, DeviceRun], None] | None = None,
                    patience: int | None = PATIENCE, learner: Learner | None = None) -> Learner:
    """ILC on the device: up to runs runs of the preset trajectory, each played by
    dev.run(ffwd=) with the device's own law and limits (the feedback always runs; the
    output limit and i2t act on the sum). A fault raises api.DeviceFaultError (the device
    stopped by it); cancelled() ends it between runs. Learns from the measured angle.
    A learner from an earlier call continues (e.g. on the same wire with a load added)."""
    recorder = _RunRecorder()
    dev.subscribe(recorder)
    dev.start_telemetry(DEVICE_SIGNALS, 1)
    try:
        for _run in range(runs):
            if cancelled():
                break
            profile = learner.profile() if learner is not None else start
            for attempt in range(RUN_ATTEMPTS):
                recorder.rows = {}
                result = dev.run(trajectory, settle_s=settle_s, ffwd=profile)
                try:
                    data = recorder.run(result.start_tick, result.ticks)
                    break
                except LostTelemetryError as exc:
                    if attempt == RUN_ATTEMPTS - 1:
                        raise
                    print(f"run repeated: {exc}", file=sys.stderr)
            if learner is None:
                learner = Learner(design, result.ticks,
                                  None if start is None else start.at_ticks(result.ticks),
                                  patience=patience or runs + 1)
            learner.record(data[:, 0] - data[:, 1], max_u=float(np.max(data[:, 2])))
            if progress:
                progress(len(learner.history) - 1,
                         DeviceRun(learner.history[-1], learner.max_u[-1], result.start_tick,
                                   result.ticks, data))
            if learner.done:
                break
    finally:
        dev.unsubscribe(recorder)
    if learner is None:
        raise ValueError("no run finished")
    return learner


def report_line(j: int, rms: float, max_u: float, file=sys.stdout) -> None:
    print(f"update {j + 1:2d}: mean RMS {rms:.4f} deg, max |u| {max_u:.3f} A", file=file,
          flush=True)


# --- the command line ----------------------------------------------------------------

def check_out(path: str) -> None:
    """--out can be written: not a directory, its directory exists and is writable
    (BadInputError, exit 12, before anything runs)."""
    from smactl.wire.errors import BadInputError

    if os.path.isdir(path):
        raise BadInputError(f"--out {path}: is a directory")
    where = os.path.dirname(path) or "."
    if not os.path.isdir(where) or not os.access(where, os.W_OK):
        raise BadInputError(f"--out {path}: cannot create a file in {where}")


def model_law_gains(law: str, gains: Mapping[str, float], params: RigParams) -> dict:
    """law's gains (LAW_GAINS) as the device parameters that run it as
    closed_loop.run(law, gains) on the plant params does: what a model profile is for."""
    from smactl.study.via_sitl import firmware_params

    values = firmware_params(law, gains, params)
    return {name: values[name] for name in LAW_GAINS[law]}


def with_device_law(profile: Profile, dev) -> Profile:
    """profile carrying the law the device runs and that law's gains as the device has
    them now: what a run on it used."""
    law = str(dev.params.get("law"))
    return replace(profile, law=law, gains={name: dev.params.get(name) for name in LAW_GAINS[law]})


def write_profile(profile: Profile, path: str) -> None:
    """profile as path, written beside it and renamed over it once complete."""
    from smactl.device.api import write_file_atomic

    write_file_atomic(path, profile.to_csv())


def load_plant(path: str | None) -> RigParams:
    """The plant model: a plant file checked as `sim --plant` checks it (BadInputError,
    exit 12), or the shipped sim/params.toml."""
    if path is None:
        return RigParams.from_file()
    from smactl.sim import plantfile
    from smactl.wire.errors import BadInputError

    try:
        return plantfile.load(path)
    except plantfile.PlantFileError as exc:
        raise BadInputError(str(exc)) from None


def law_for(law: str, mbar: float | None) -> dict:
    """The gains a profile is computed for: the firmware's defaults of law, the
    TDE-HTSMC's with FFWD_TDESMC's m-bar, or mbar where given (the TDE laws)."""
    base = dict(FFWD_TDESMC if law == "tdesmc" else closed_loop.DEFAULT_GAINS[law])
    if mbar is not None:
        if law == "pid":
            from smactl.wire.errors import UsageError

            raise UsageError("--mbar is a TDE law's gain (tdesmc, lsmc), not the PID's")
        base["mbar"] = mbar
    return base


def feedforward_main(args) -> int:
    """`smactl feedforward TRAJ`: model_profile on the plant model, written to --out."""
    check_out(args.out)
    params = load_plant(args.plant)
    gains = law_for(args.law, args.mbar)
    rig = ModelRig(args.trajectory, params, args.law, gains)
    design = default_design(args.law, gains, rig.i_max())
    print(f"ILC on the model ({args.plant or 'sim/params.toml'}), {args.trajectory}, law "
          f"{args.law}: {design.describe()}; {MODEL_REPEATS} runs an update", file=sys.stderr)
    updates = []
    profile, report = model_profile(rig, args.runs, design, args.seed,
                                    progress=lambda j, r: updates.append(float(np.max(r["u"]))))
    for j, (rms, max_u) in enumerate(zip(report["rms_per_run"], updates, strict=True)):
        report_line(j, rms, max_u, sys.stderr)
    profile = replace(profile, law=args.law, gains=model_law_gains(args.law, gains, params))
    write_profile(profile, args.out)
    law = f"{args.law}" + (f" with mbar = {gains['mbar']:.6g}" if "mbar" in gains else "")
    h = report["rms_per_run"]
    print(f"best: update {report['best_run'] + 1} of {len(h)}, mean RMS {h[report['best_run']]:.4f} "
          f"deg on the model (no profile: {h[0]:.4f}); wrote {args.out} ({len(profile.knots)} "
          f"knots of {profile.knot_ticks} ms) for {law}")
    return 0


def device_design(dev, plant: RigParams | None = None,
                  trajectory: str | None = None) -> tuple[Design, str]:
    """The design for the law the device runs (its own gains and i_max), and a line naming
    that law: default_design, or with a plant model the one choose_design finds for
    trajectory on it (the device's law gains, the firmware's defaults for the rest)."""
    law = str(dev.params.get("law"))
    if law not in closed_loop.LAWS:
        from smactl.wire.errors import UsageError

        raise UsageError(f"learn needs a feedback law (tdesmc, pid, lsmc); the device runs {law}")
    if law == "pid":
        gains = {"kp": dev.params.get("pid_kp")}
        what = f"pid, kp {gains['kp']:.4g} A/deg"
    else:
        gains = {name: dev.params.get(name) for name in ("lambda1", "lambda2", "k", "mbar")}
        gains["delay"] = dev.params.get("est_delay")
        what = f"{law}, mbar {gains['mbar']:.6g}"
    i_max = float(dev.params.get("i_max"))
    if plant is None:
        return default_design(law, gains, i_max), what
    rig = ModelRig(trajectory, plant, law,
                   {**closed_loop.DEFAULT_GAINS[law], **gains, "u_max": i_max})
    design, _scores = choose_design(rig)
    return design, f"{what}; the design chosen on the plant model"
