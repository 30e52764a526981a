"""Feed-forward current profiles as the firmware plays them (firmware/core/ffwd.h).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

A profile is int16 knots in 1/8192 A, one every 16 or 32 ticks (ms), linear in between,
its last knot held after the end; tick 0 is the trajectory's start, and the first knot
is held while the run settles. at_ticks() mirrors ffwd_at() in integers, so that a
profile computed here plays on the device to the last Q16.16 bit
(tests/test_ffwd_core.py checks it against the C). The CSV form is `t,current`: the
knots' times in seconds from 0, evenly 16 or 32 ms apart, and their currents in A.

A profile is for the law and gains it was learned with: it may carry them (law, gains:
device parameter names to values), written as `# law=NAME` and `# NAME=VALUE` lines
before the header; Device.run/stream then refuse another law and play it with its gains.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from smactl.wire import strict
from smactl.wire.codec import PARAMS
from smactl.wire.errors import BadInputError

KNOT_FRAC_BITS = 13                   # a knot is Q2.13 [A]: FFWD_KNOT_FRAC_BITS
KNOT_SCALE = 1 << KNOT_FRAC_BITS      # knots per A
KNOT_MAX_A = 2.0                      # FFWD_KNOT_MAX: the largest i_max
CAPACITY = 4096                       # FFWD_CAPACITY: 65 s at 16 ms, 131 s at 32 ms
KNOT_TICKS = (16, 32)                 # 1 << FFWD_SHIFT_MIN .. 1 << FFWD_SHIFT_MAX
CSV_HEADER = ("t", "current")
_Q16_PER_KNOT = 1 << (16 - KNOT_FRAC_BITS)
LAW_KEY = "law"
# The runtime parameters each law's step reads (firmware/app/control.c, build): a
# profile's gains. The measurement chain (prefilter, est_delay) and the limits are the
# device's, not the profile's, and cannot change while a run holds.
LAW_GAINS = {
    "tdesmc": ("lambda1", "lambda2", "k", "mbar", "eta_alpha", "hold_band", "ff_current",
               "ff_velocity", "ff_lead", "ivf_gain"),
    "lsmc": ("lsmc_lambda", "lambda2", "mbar", "eta_alpha"),
    "pid": ("pid_kp", "pid_ki", "pid_kd", "pid_deriv_alpha"),
}


def _check_knot_ticks(knot_ticks: int) -> int:
    if knot_ticks not in KNOT_TICKS:
        raise ValueError(f"knot_ticks must be 16 or 32, not {knot_ticks!r}")
    return int(knot_ticks)


def _check_amps(amps) -> np.ndarray:
    """amps as a 1-D float array of 1..CAPACITY finite currents within +-KNOT_MAX_A."""
    values = np.asarray(amps, dtype=float)
    if values.ndim != 1 or not 1 <= values.size <= CAPACITY:
        raise ValueError(f"a profile has 1 to {CAPACITY} knots, not shape {values.shape}")
    bad = ~np.isfinite(values) | (np.abs(values) > KNOT_MAX_A)
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(f"knot {k}: current {float(values[k])!r} A is not a finite number "
                         f"within +-{KNOT_MAX_A:g} A")
    return values


def check_law(law: str) -> str:
    """law if it is one of the device's (the parameter law's values), else ValueError."""
    if law not in PARAMS[LAW_KEY].values:
        raise ValueError(f"law {law!r} is not one of {'|'.join(PARAMS[LAW_KEY].values)}")
    return law


def check_gain(law: str, name: str, value: float) -> float:
    """value as the gain name of law: one of LAW_GAINS[law], a finite number within the
    parameter's range; ValueError otherwise."""
    if name not in LAW_GAINS[law]:
        raise ValueError(f"{name} is not a gain of {law} (its gains: "
                         f"{', '.join(LAW_GAINS[law])})")
    q = PARAMS[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ValueError(f"{name} = {value!r} is not a finite number")
    if not q.min <= value <= q.max:
        raise ValueError(f"{name} = {value:g} outside [{q.min:g}, {q.max:g}] {q.unit}".rstrip())
    return float(value)


@dataclass(frozen=True, eq=False)
class Profile:
    """A feed-forward current profile: knots (int16, 1/8192 A, read-only) every
    knot_ticks (16 or 32) ticks. Build it with from_amps or from_ticks. law and gains
    (device parameter names of LAW_GAINS[law] to values, read-only) say what it was
    learned with, when known; gains need the law."""

    knots: np.ndarray
    knot_ticks: int = 16
    law: str | None = None
    gains: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        knots = np.asarray(self.knots)
        if knots.dtype != np.int16:
            raise ValueError(f"knots are int16 in 1/{KNOT_SCALE} A, not {knots.dtype}")
        _check_amps(knots / KNOT_SCALE)
        knots = knots.copy()
        knots.flags.writeable = False
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "knot_ticks", _check_knot_ticks(self.knot_ticks))
        if self.law is None and self.gains:
            raise ValueError("gains need the law they are gains of")
        law = None if self.law is None else check_law(self.law)
        gains = {name: check_gain(law, name, v) for name, v in dict(self.gains).items()}
        object.__setattr__(self, "gains", MappingProxyType(gains))

    @classmethod
    def from_amps(cls, amps_at_knots, knot_ticks: int = 16) -> Profile:
        """The profile whose knots are amps_at_knots [A], rounded to the nearest
        1/8192 A (ties to even); ValueError for none, more than CAPACITY, a non-finite
        current or one beyond +-KNOT_MAX_A."""
        amps = _check_amps(amps_at_knots)
        return cls(np.rint(amps * KNOT_SCALE).astype(np.int16), knot_ticks)

    @classmethod
    def from_ticks(cls, amps_per_tick, knot_ticks: int = 16) -> Profile:
        """The profile that plays amps_per_tick [A, one per tick from 0]: its value at
        every knot_ticks-th tick is a knot, so the profile follows it within the
        linear interpolation's error."""
        values = np.asarray(amps_per_tick, dtype=float)
        if values.ndim != 1:
            raise ValueError(f"amps_per_tick is one current per tick, not shape {values.shape}")
        return cls.from_amps(values[::_check_knot_ticks(knot_ticks)], knot_ticks)

    @property
    def amps(self) -> np.ndarray:
        """The knots' currents [A]."""
        return self.knots / KNOT_SCALE

    @property
    def ticks(self) -> int:
        """The ticks the knots span (knot k owns ticks k * knot_ticks onwards)."""
        return int(self.knots.size) * self.knot_ticks

    def at_ticks_q16(self, n: int) -> np.ndarray:
        """The current [Q16.16 A, int32] the firmware plays at ticks 0..n-1: ffwd_at()."""
        shift = self.knot_ticks.bit_length() - 1
        tick = np.arange(int(n), dtype=np.int64)
        i = tick >> shift
        count = self.knots.size
        knots = self.knots.astype(np.int64)
        inner = i + 1 < count
        a = knots[np.minimum(i, count - 1)]
        step = knots[np.minimum(i + 1, count - 1)] - a
        frac = tick & (self.knot_ticks - 1)
        # The C's arithmetic shift of the rounded product; numpy's >> on int64 is one too.
        ramp = (step * frac * _Q16_PER_KNOT + (1 << (shift - 1))) >> shift
        q16 = np.where(inner, a * _Q16_PER_KNOT + ramp, knots[-1] * _Q16_PER_KNOT)
        return q16.astype(np.int32)

    def at_ticks(self, n: int) -> np.ndarray:
        """The current [A] the firmware plays at ticks 0..n-1 (exact: Q16.16 / 2^16)."""
        return self.at_ticks_q16(n) / 65536.0

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Profile):
            return NotImplemented
        return (self.knot_ticks == other.knot_ticks and np.array_equal(self.knots, other.knots)
                and self.law == other.law and dict(self.gains) == dict(other.gains))

    def __hash__(self) -> int:
        return hash((self.knot_ticks, self.knots.tobytes(), self.law,
                     tuple(sorted(self.gains.items()))))

    def to_csv(self) -> str:
        """The profile as CSV text: `# law=NAME` and a `# NAME=VALUE` line per gain when
        it has them (values exact: repr), then t,current (exact: a knot is a short
        binary fraction)."""
        rows = [] if self.law is None else [f"# {LAW_KEY}={self.law}"]
        rows += [f"# {name}={value!r}" for name, value in self.gains.items()]
        rows += [",".join(CSV_HEADER)]
        rows += [f"{k * self.knot_ticks / 1000:.3f},{a!r}"
                 for k, a in enumerate(self.amps.tolist())]
        return "\n".join(rows) + "\n"

    def save(self, path: str | os.PathLike) -> None:
        """Write the profile as CSV (to_csv())."""
        with open(path, "w", newline="") as f:
            f.write(self.to_csv())

    @classmethod
    def load(cls, path: str | os.PathLike) -> Profile:
        """The profile in a CSV file as save() writes it; BadInputError naming the file
        and line for a wrong header, a row of other than two numbers, a non-finite or
        out-of-range current, or times other than 0, dt, 2 dt... with dt 16 or 32 ms;
        before the header, for a `# KEY=VALUE` line other than a law of the device's or
        one of its gains, finite and within the parameter's range, each once (other
        comments are skipped). A one-knot file is a constant, read as knot_ticks 16."""
        times, amps = [], []
        metadata: dict[str, tuple[int, str]] = {}
        law, gains = None, {}
        for line, cells in _rows(path, metadata):
            if cells is None:  # the header: the lines before it are read
                law, gains = _metadata(path, metadata)
                continue
            if len(cells) != 2:
                raise BadInputError(f"{path}:{line}: want t,current, not {len(cells)} cells")
            values = []
            for text, what in zip(cells, CSV_HEADER, strict=True):
                try:
                    values.append(strict.finite(text))
                except ValueError:
                    raise BadInputError(f"{path}:{line}: {what} {text!r} is not a finite "
                                        "number") from None
            t, current = values
            if abs(current) > KNOT_MAX_A:
                raise BadInputError(f"{path}:{line}: current {current:g} A outside "
                                    f"+-{KNOT_MAX_A:g} A")
            if len(times) == 1:
                dt_ms = round((t - times[0]) * 1000)
                if dt_ms not in KNOT_TICKS or abs((t - times[0]) * 1000 - dt_ms) > 1e-6:
                    raise BadInputError(f"{path}:{line}: t {t:g} s: knots lie 0.016 or "
                                        f"0.032 s apart, not {t - times[0]:g} s")
            want_ms = len(times) * (dt_ms if len(times) else 0)
            if abs(t * 1000 - want_ms) > 1e-6:
                raise BadInputError(f"{path}:{line}: t {t:g} s, want {want_ms / 1000:g} s "
                                    "(knots evenly spaced from 0)")
            if len(times) == CAPACITY:
                raise BadInputError(f"{path}:{line}: more than {CAPACITY} knots")
            times.append(t)
            amps.append(current)
        if not amps:
            raise BadInputError(f"{path}: no knots")
        profile = cls.from_amps(amps, dt_ms if len(amps) > 1 else KNOT_TICKS[0])
        return cls(profile.knots, profile.knot_ticks, law, gains)


def _metadata(path, metadata: dict[str, tuple[int, str]]) -> tuple[str | None, dict]:
    """The law and gains of the `# KEY=VALUE` lines (key: (line, value text));
    BadInputError naming the file and the line of the first that breaks a rule."""
    law = None
    if LAW_KEY in metadata:
        line, text = metadata[LAW_KEY]
        try:
            law = check_law(text)
        except ValueError as exc:
            raise BadInputError(f"{path}:{line}: {exc}") from None
    gains = {}
    for name, (line, text) in metadata.items():
        if name == LAW_KEY:
            continue
        if all(name not in g for g in LAW_GAINS.values()):
            raise BadInputError(f"{path}:{line}: unknown key {name!r} (want {LAW_KEY} or a "
                                "law's gain)")
        if law is None:
            raise BadInputError(f"{path}:{line}: {name} needs a `# {LAW_KEY}=...` line")
        try:
            value = strict.finite(text)
        except ValueError:
            raise BadInputError(f"{path}:{line}: {name} {text!r} is not a finite number") \
                from None
        try:
            gains[name] = check_gain(law, name, value)
        except ValueError as exc:
            raise BadInputError(f"{path}:{line}: {exc}") from None
    return law, gains


def _rows(path: str | os.PathLike,
          metadata: dict[str, tuple[int, str]]) -> Iterator[tuple[int, list[str] | None]]:
    """(line number, cells) of the data rows after the t,current header, and (its line,
    None) for the header itself; blank rows and # comments skipped; a comment KEY=VALUE
    before the header goes to metadata as KEY: (line, VALUE). BadInputError for a file
    that is not text CSV, has no header or a key twice."""
    try:
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = None
            for cells in reader:
                if cells and cells[0].startswith("#") and header is None:
                    _metadata_line(path, reader.line_num, ",".join(cells), metadata)
                if not cells or not any(c.strip() for c in cells) or cells[0].startswith("#"):
                    continue
                cells = [c.strip() for c in cells]
                if header is None:
                    header = cells
                    if tuple(cells) != CSV_HEADER:
                        raise BadInputError(f"{path}:{reader.line_num}: the header must be "
                                            f"{','.join(CSV_HEADER)}, not {','.join(cells)!r}")
                    yield reader.line_num, None
                    continue
                yield reader.line_num, cells
    except OSError as exc:
        raise BadInputError(f"{path}: cannot read ({exc.strerror})") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise BadInputError(f"{path}: not a CSV text file ({exc})") from None


def _metadata_line(path, line: int, text: str, metadata: dict[str, tuple[int, str]]) -> None:
    """A comment line before the header: KEY=VALUE into metadata, other text ignored."""
    key, sep, value = text[1:].partition("=")
    if not sep:
        return
    key = key.strip()
    if key in metadata:
        raise BadInputError(f"{path}:{line}: {key} given twice (first on line "
                            f"{metadata[key][0]})")
    metadata[key] = (line, value.strip())
