"""Feed-forward current profiles as the firmware plays them (firmware/core/ffwd.h).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

A profile is int16 knots in 1/8192 A, one every 16 or 32 ticks (ms), linear in between,
its last knot held after the end; tick 0 is the trajectory's start, and the first knot
is held while the run settles. at_ticks() mirrors ffwd_at() in integers, so that a
profile computed here plays on the device to the last Q16.16 bit
(tests/test_ffwd_core.py checks it against the C). The CSV form is `t,current`: the
knots' times in seconds from 0, evenly 16 or 32 ms apart, and their currents in A.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from smactl.wire import strict
from smactl.wire.errors import BadInputError

KNOT_FRAC_BITS = 13                   # a knot is Q2.13 [A]: FFWD_KNOT_FRAC_BITS
KNOT_SCALE = 1 << KNOT_FRAC_BITS      # knots per A
KNOT_MAX_A = 2.0                      # FFWD_KNOT_MAX: the largest i_max
CAPACITY = 4096                       # FFWD_CAPACITY: 65 s at 16 ms, 131 s at 32 ms
KNOT_TICKS = (16, 32)                 # 1 << FFWD_SHIFT_MIN .. 1 << FFWD_SHIFT_MAX
CSV_HEADER = ("t", "current")
_Q16_PER_KNOT = 1 << (16 - KNOT_FRAC_BITS)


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


@dataclass(frozen=True, eq=False)
class Profile:
    """A feed-forward current profile: knots (int16, 1/8192 A, read-only) every
    knot_ticks (16 or 32) ticks. Build it with from_amps or from_ticks."""

    knots: np.ndarray
    knot_ticks: int = 16

    def __post_init__(self) -> None:
        knots = np.asarray(self.knots)
        if knots.dtype != np.int16:
            raise ValueError(f"knots are int16 in 1/{KNOT_SCALE} A, not {knots.dtype}")
        _check_amps(knots / KNOT_SCALE)
        knots = knots.copy()
        knots.flags.writeable = False
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "knot_ticks", _check_knot_ticks(self.knot_ticks))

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
        return self.knot_ticks == other.knot_ticks and np.array_equal(self.knots, other.knots)

    def __hash__(self) -> int:
        return hash((self.knot_ticks, self.knots.tobytes()))

    def to_csv(self) -> str:
        """The profile as CSV text (t,current; exact: a knot is a short binary fraction)."""
        rows = [",".join(CSV_HEADER)]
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
        out-of-range current, or times other than 0, dt, 2 dt... with dt 16 or 32 ms.
        A one-knot file is a constant, read as knot_ticks 16."""
        times, amps = [], []
        for line, cells in _rows(path):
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
        return cls.from_amps(amps, dt_ms if len(amps) > 1 else KNOT_TICKS[0])


def _rows(path: str | os.PathLike) -> Iterator[tuple[int, list[str]]]:
    """(line number, cells) of the data rows after the t,current header; blank rows and
    # comments skipped; BadInputError for a file that is not text CSV or has no header."""
    try:
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = None
            for cells in reader:
                if not cells or not any(c.strip() for c in cells) or cells[0].startswith("#"):
                    continue
                cells = [c.strip() for c in cells]
                if header is None:
                    header = cells
                    if tuple(cells) != CSV_HEADER:
                        raise BadInputError(f"{path}:{reader.line_num}: the header must be "
                                            f"{','.join(CSV_HEADER)}, not {','.join(cells)!r}")
                    continue
                yield reader.line_num, cells
    except OSError as exc:
        raise BadInputError(f"{path}: cannot read ({exc.strerror})") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise BadInputError(f"{path}: not a CSV text file ({exc})") from None
