"""Physical-unit configuration of the firmware control laws, and their cffi handles.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Units everywhere on the host: angle [deg], velocity [deg/s], acceleration [deg/s^2],
current [A], time [s]. The firmware's fixed-point formats are in docs/fixed-point.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from smactl._native._smacore import ffi, lib
from smactl.fixedpoint import CTRL_RATE_HZ as RATE_HZ
from smactl.fixedpoint import Q8, Q16, Q31, from_q8, from_q16, lpf_alpha, to_q16, to_q31

__all__ = ["Q8", "Q16", "Q31", "RATE_HZ", "from_q8", "from_q16", "lpf_alpha", "to_q16", "to_q31"]

@dataclass
class Measurement:
    """The angle prefilter and differentiation spacing shared by all laws."""

    prefilter_order: int = 1
    prefilter_hz: float = 50.0
    delay: int = 1

    def fill(self, c) -> None:
        c.prefilter_order = self.prefilter_order
        c.prefilter_alpha = to_q31(lpf_alpha(self.prefilter_hz))
        c.delay = self.delay


@dataclass
class Limit:
    u_max: float = 2.0
    slew_per_s: float = 0.0  # 0 = no slew limit

    def fill(self, c) -> None:
        c.u_max = to_q16(self.u_max)
        c.slew_max = to_q16(self.slew_per_s / RATE_HZ)


@dataclass
class TdesmcGains:
    """Eq. (14). lambda1 [deg/s], lambda2 [1/s], k [1/deg], mbar [A/(deg/s^2)]."""

    lambda1: float = 8.0
    lambda2: float = 8.0
    k: float = 1.0
    mbar: float = 0.001
    eta_hz: float = 0.0  # low-pass on the estimate; 0 = none (paper)
    meas: Measurement = field(default_factory=Measurement)
    limit: Limit = field(default_factory=Limit)

    def fill_tde(self, t) -> None:
        t.mbar = to_q31(self.mbar)
        t.eta_alpha = to_q31(lpf_alpha(self.eta_hz)) if self.eta_hz > 0 else 0
        self.limit.fill(t.limit)


@dataclass
class LsmcGains(TdesmcGains):
    """Linear surface s = e-dot + lambda1 e with the same TDE; k is unused."""


@dataclass
class PidGains:
    """Eq. (15). kp [A/deg], ki [A/(deg s)], kd [A/(deg/s)]."""

    kp: float = 3.968
    ki: float = 0.1579
    kd: float = 0.1595
    deriv_hz: float = 0.0  # low-pass on e-dot; 0 = none
    meas: Measurement = field(default_factory=Measurement)
    limit: Limit = field(default_factory=Limit)


class Law:
    """One firmware law instance in the native build: init from gains, reset, step."""

    def __init__(self, gains: TdesmcGains | LsmcGains | PidGains):
        self.gains = gains
        if isinstance(gains, LsmcGains):
            self.kind = "lsmc"
            cfg = ffi.new("struct lsmc_config *")
        elif isinstance(gains, TdesmcGains):
            self.kind = "tdesmc"
            cfg = ffi.new("struct tdesmc_config *")
        else:
            self.kind = "pid"
            cfg = ffi.new("struct pid_config *")
        gains.meas.fill(cfg.est)
        if self.kind == "pid":
            cfg.kp, cfg.ki, cfg.kd = to_q16(gains.kp), to_q16(gains.ki), to_q16(gains.kd)
            cfg.deriv_alpha = to_q31(lpf_alpha(gains.deriv_hz)) if gains.deriv_hz > 0 else 0
            gains.limit.fill(cfg.limit)
        else:
            gains.fill_tde(cfg.tde)
            cfg.lambda1, cfg.lambda2 = to_q16(gains.lambda1), to_q16(gains.lambda2)
            if self.kind == "tdesmc":
                cfg.k = to_q16(gains.k)
        self.cfg = cfg
        self.state = ffi.new(f"struct {self.kind} *")
        self._init = getattr(lib, f"{self.kind}_init")
        self._reset = getattr(lib, f"{self.kind}_reset")
        self._step = getattr(lib, f"{self.kind}_step")
        self._ref = ffi.new("struct traj_point *")
        self._init(self.state, cfg)

    def reset(self, angle: float, u: float) -> None:
        self._reset(self.state, to_q16(angle), to_q16(u))

    def step_raw(self, ref_angle: int, ref_velocity: int, ref_accel: int, angle: int) -> int:
        """Fixed-point step: Q16.16 angles/velocity, Q24.8 accel; returns Q16.16 [A]."""
        r = self._ref
        r.angle, r.velocity, r.accel = ref_angle, ref_velocity, ref_accel
        return self._step(self.state, r, angle)

    @property
    def signals(self):
        return self.state.sig
