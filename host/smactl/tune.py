"""Tuning rules of the paper: PID by PSO on the MSE, m-bar raised until the input turns noisy.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from smactl import closed_loop, pso
from smactl.protocol import PAPER_PRESETS

PID_TRAJECTORIES = tuple(PAPER_PRESETS)
# PSO box in firmware units: Kp [A/deg], Ki [A/(deg s)], Kd [A s/deg].
PID_LOWER, PID_UPPER = (0.0, 0.0, 0.0), (10.0, 4.0, 1.0)

# The noise criterion of the m-bar rule (docs/measurement-chain.md): the RMS of the
# control input above NOISE_CUTOFF_HZ, where the wire's 2.4 s thermal lag no longer
# follows and current only chatters. The threshold is 10 % of the 2 A range: there the
# chatter adds (0.2 / 1.3)^2 = 2.4 % to the wire's i^2 heating at a typical 1.3 A.
NOISE_CUTOFF_HZ = 5.0
NOISE_THRESHOLD_A = 0.2
MBAR_SWEEP = tuple(float(m) for m in np.geomspace(1e-5, 1.95e-3, 17))


def input_noise(u: np.ndarray, rate_hz: int = closed_loop.CTRL_RATE_HZ) -> float:
    """RMS [A] of u above NOISE_CUTOFF_HZ (an ideal high-pass by FFT)."""
    spectrum = np.fft.rfft(u)
    spectrum[np.fft.rfftfreq(u.size, 1.0 / rate_hz) < NOISE_CUTOFF_HZ] = 0
    return float(np.sqrt(np.mean(np.fft.irfft(spectrum, u.size) ** 2)))


def pid_cost(gains: np.ndarray, seed: int, fixed: Mapping[str, float]) -> float:
    """The PSO objective: mean over the three trajectories of the MSE [deg^2]."""
    kp, ki, kd = (float(g) for g in gains)
    g = {**fixed, "kp": kp, "ki": ki, "kd": kd}
    mse = [closed_loop.run("pid", g, t, seed=seed)["rms"] ** 2 for t in PID_TRAJECTORIES]
    return float(np.mean(mse))


def tune_pid(map_fn: Callable, seed: int, iterations: int, particles: int = 16,
             progress: Callable[[int, float], None] | None = None,
             fixed: Mapping[str, float] | None = None) -> tuple[dict[str, float], pso.PsoResult]:
    """PSO over (Kp, Ki, Kd); map_fn(fn, list) evaluates a swarm (e.g. Pool.map)."""
    fixed = dict(fixed or {})

    def batch(x: np.ndarray) -> list[float]:
        return map_fn(_PidCost(seed, fixed), list(x))

    result = pso.minimise(batch, PID_LOWER, PID_UPPER, particles, iterations, seed, progress)
    kp, ki, kd = (float(v) for v in result.best)
    return {**fixed, "kp": kp, "ki": ki, "kd": kd}, result


@dataclass
class _PidCost:
    """Picklable objective for a process pool."""

    seed: int
    fixed: dict[str, float] = field(default_factory=dict)

    def __call__(self, gains: np.ndarray) -> float:
        return pid_cost(gains, self.seed, self.fixed)


@dataclass
class MbarSweep:
    mbar: list[float]
    noise_a: list[float]
    rms_deg: list[float]
    chosen: float


def tune_mbar(map_fn: Callable, gains: Mapping[str, float], seed: int,
              trajectory: str = "mid") -> MbarSweep:
    """The paper's rule: raise m-bar from a small value; keep the last one before the
    control input becomes noisy (input_noise above NOISE_THRESHOLD_A)."""
    results = map_fn(_MbarRun(dict(gains), seed, trajectory), list(MBAR_SWEEP))
    noise = [r[0] for r in results]
    rms = [r[1] for r in results]
    chosen = MBAR_SWEEP[0]
    for m, n in zip(MBAR_SWEEP, noise):
        if n > NOISE_THRESHOLD_A:
            break
        chosen = m
    return MbarSweep(list(MBAR_SWEEP), noise, rms, chosen)


@dataclass
class _MbarRun:
    gains: dict[str, float]
    seed: int
    trajectory: str

    def __call__(self, mbar: float) -> tuple[float, float]:
        r = closed_loop.run("tdesmc", {**self.gains, "mbar": mbar}, self.trajectory,
                            seed=self.seed)
        return input_noise(r["u"]), float(r["rms"])
