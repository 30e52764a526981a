"""Closed-loop runs of the firmware laws against the simulated rig, in lockstep in C.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping, Sequence

import numpy as np

from smactl._native._smaplant import ffi, lib
from smactl.sim.gains import fill_config, from_mapping
from smactl.sim.plant import RigParams
from smactl.wire.codec import PAPER_PRESETS
from smactl.wire.ffwd import Profile
from smactl.wire.fixedpoint import CTRL_RATE_HZ, Q16, to_q16

# Like the firmware, a law starts with no current and holds the trajectory's start this
# long before t = 0: long enough for the wire to reheat and the loop to settle.
SETTLE_S = 15.0
LAWS = {"pid": lib.LOOP_PID, "tdesmc": lib.LOOP_TDESMC, "lsmc": lib.LOOP_LSMC}
# A loop_config points at its profile's knots: they live as long as it does.
_KNOTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

# The paper's PSO-PID gains read as volts per degree, times the 0.4 A/V converter.
PAPER_PID = {"kp": 9.92 * 0.4, "ki": 0.3947 * 0.4, "kd": 0.3987 * 0.4,
             "prefilter_order": 1, "delay": 1, "deriv_cutoff": 20.0}
# The paper's TDE-HTSMC gains with the measurement chain this rig needs
# (docs/measurement-chain.md): one 5 Hz prefilter section, differences over n = 8
# samples, a 20 Hz low-pass on eta-hat. m-bar is then set by tune.tune_mbar.
PAPER_TDESMC = {"lambda1": 8.0, "lambda2": 8.0, "k": 1.0, "mbar": 0.001,
                "prefilter_order": 1, "prefilter_cutoff": 5.0, "delay": 8,
                "eta_cutoff": 20.0}
# Eq. (14) as printed: the paper's first-order LPF only, delay 1, no filter on eta-hat.
PLAIN_PAPER_TDESMC = {"lambda1": 8.0, "lambda2": 8.0, "k": 1.0, "mbar": 0.001,
                      "prefilter_order": 1, "delay": 1, "eta_cutoff": None}
# The product's default law (docs/control.md): the same chain, gains tuned by
# tune.tune_tdesmc on the shipped rig (PSO seed 1, 25 iterations, its cost over noise
# seeds 1-5, against the seed-1 PSO-PID's RMS of 30 iterations), a reversal/velocity
# feed-forward with its lead and hold-and-track at set points with the band of
# tune.hold_band_for. The firmware's defaults (firmware/app/schema.toml) carry the same
# numbers. Eight significant digits: the closed loop is sensitive to the last Q16.16 bit
# of a gain (docs/control.md), so the defaults are the tuner's output, not a rounding of it.
DEFAULT_TDESMC = {**PAPER_TDESMC, "lambda1": 26.037815, "lambda2": 0.5945588,
                  "k": 1.6562384, "mbar": 0.00087063149, "ff_current": 0.46833356,
                  "ff_velocity": 0.3, "ff_lead": 0.058980987, "hold_band": 0.04,
                  "ivf_gain": 0.0, "ref_preview": 0.0}
DEFAULT_GAINS = {"pid": PAPER_PID, "tdesmc": PAPER_TDESMC,
                 "lsmc": {**PAPER_TDESMC, "lambda1": 10.0}}


def _fill_law(cfg, law: str, gains: Mapping[str, float], params: RigParams) -> None:
    g = from_mapping(law, gains, params.sensor["lpf_cutoff"], params.rig["vi_max"])
    fill_config(getattr(cfg, law), g)


def _fill_trajectory(seq, trajectory: str | Sequence[tuple[float, float, float]]) -> None:
    """A paper preset name, or moves (from_deg, to_deg, seconds) played back to back."""
    if isinstance(trajectory, str):
        lib.traj_seq_paper(seq, PAPER_PRESETS[trajectory])
        return
    if not 1 <= len(trajectory) <= len(seq.moves):
        raise ValueError(f"a trajectory has 1 to {len(seq.moves)} moves")
    for i, (start, end, seconds) in enumerate(trajectory):
        lib.traj_move_quintic(ffi.addressof(seq.moves[i]), to_q16(start), to_q16(end),
                              round(seconds * CTRL_RATE_HZ))
    seq.count = len(trajectory)


def loop_config(law: str, gains: Mapping[str, float] | None,
                trajectory: str | Sequence[tuple[float, float, float]], params: RigParams,
                load_change_tick: int | None = None, load_after: float | None = None,
                ticks: int | None = None, settle_s: float = 0.0, ffwd: Profile | None = None):
    """The C struct loop_config for one closed loop; arguments as for run()."""
    if law not in LAWS:
        raise ValueError(f"law must be one of {sorted(LAWS)}")
    cfg = ffi.new("struct loop_config *")
    cfg.law = LAWS[law]
    _fill_law(cfg, law, {**DEFAULT_GAINS[law], **(gains or {})}, params)
    _fill_trajectory(ffi.addressof(cfg.traj), trajectory)
    cfg.ticks = int(ticks if ticks is not None else lib.traj_seq_ticks(ffi.addressof(cfg.traj)))
    cfg.settle_ticks = round(settle_s * CTRL_RATE_HZ)
    cfg.load_change_tick = lib.LOOP_NO_LOAD_CHANGE if load_change_tick is None else load_change_tick
    cfg.load_after = load_after if load_after is not None else params.added_load()
    cfg.preview_ticks = round(float((gains or {}).get("ref_preview", 0.0)) * CTRL_RATE_HZ)
    if ffwd is not None:
        knots = ffi.new("int16_t[]", ffwd.knots.tolist())
        _KNOTS[cfg] = knots
        cfg.ffwd_knots = knots
        cfg.ffwd_count = len(knots)
        cfg.ffwd_shift = ffwd.knot_ticks.bit_length() - 1
    return cfg


def run(law: str = "tdesmc", gains: Mapping[str, float] | None = None,
        trajectory: str | Sequence[tuple[float, float, float]] = "mid", seed: int = 1,
        load_change_tick: int | None = None, load_after: float | None = None,
        params: RigParams | None = None, ticks: int | None = None,
        settle_s: float = SETTLE_S,
        ffwd: Profile | None = None) -> dict[str, np.ndarray | float]:
    """Run one closed loop and return per-tick arrays plus error statistics.

    gains override DEFAULT_GAINS[law] entry by entry (units: deg, s, A, Hz cutoffs).
    The load after load_change_tick defaults to the file's +118 % of the nominal load.
    Errors are theta_d minus the true simulated angle (rms, max) and minus the
    measured angle (rms_meas, max_meas), over the recorded ticks.
    ffwd is a feed-forward profile played as the firmware plays it (smactl.wire.ffwd):
    its tick 0 at t = 0, its first knot while settling, added to the law's output.
    """
    params = params or RigParams.from_file()
    cfg = loop_config(law, gains, trajectory, params, load_change_tick, load_after, ticks,
                      settle_s, ffwd)
    n = cfg.ticks
    doubles = ("theta_ref", "theta_true", "theta_meas", "current", "temperature", "xi")
    out: dict[str, np.ndarray | float] = {k: np.empty(n) for k in doubles}
    out["u_q16"] = np.empty(n, dtype=np.int32)
    out["dac_code"] = np.empty(n, dtype=np.int32)
    trace = ffi.new("struct loop_trace *")
    for k in doubles:
        setattr(trace, k, ffi.from_buffer("double[]", out[k]))
    trace.u = ffi.from_buffer("int32_t[]", out["u_q16"])
    trace.dac_code = ffi.from_buffer("int32_t[]", out["dac_code"])
    rc = lib.loop_run(cfg, params.plant_struct(), params.rig_struct(seed), trace)
    if rc == -2:
        raise ValueError("the trajectory starts outside the stroke")
    if rc != 0:
        raise ValueError("plant or rig parameters out of range")

    out["t"] = np.arange(n) / CTRL_RATE_HZ
    out["u"] = out["u_q16"] / Q16
    out.update(error_stats(out))
    return out


def error_stats(out: Mapping[str, np.ndarray]) -> dict[str, np.ndarray | float]:
    """The error theta_d - true angle with its RMS and max, and both against the measured angle."""
    error = out["theta_ref"] - out["theta_true"]
    error_meas = out["theta_ref"] - out["theta_meas"]
    return {"error": error,
            "rms": float(np.sqrt(np.mean(error**2))), "max": float(np.max(np.abs(error))),
            "rms_meas": float(np.sqrt(np.mean(error_meas**2))),
            "max_meas": float(np.max(np.abs(error_meas)))}
