"""traj_eval in 32-bit products: equal to its int64 definition, also where the rounded
2^48 / T carries the phase past 1 at a long move's end.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import pytest
from smactl._native._smacore import ffi, lib

Q30 = 1 << 30


def sat(x: int) -> int:
    return max(-(1 << 31), min((1 << 31) - 1, x))


def rr(x: int, n: int) -> int:
    return (x + (1 << (n - 1))) >> n


def cdiv(a: int, b: int) -> int:
    """C's division of integers: the quotient truncated towards zero."""
    q = abs(a) // abs(b)
    return q if (a < 0) == (b < 0) else -q


def definition(frm: int, to: int, ticks: int, tick: int) -> tuple[int, int, int]:
    """traj_move_quintic and traj_eval as written in int64 (exact Python integers)."""
    delta = sat(to - frm)
    inv = ((1 << 48) + ticks // 2) // ticks
    velocity = cdiv((to - frm) * 1000, ticks)
    velocity_scale = sat(velocity)
    accel_scale = max(-Q30, min(Q30, cdiv(velocity * 1000, ticks)))
    tau = (tick * inv) >> 18
    tau2 = rr(tau * tau, 30)
    one_minus = Q30 - tau
    tau3 = rr(tau2 * tau, 30)
    p = rr(tau3 * (10 * Q30 - 15 * tau + 6 * tau2), 30)
    om2 = rr(one_minus * one_minus, 30)
    dp = 30 * rr(tau2 * om2, 30)
    ddp = 60 * rr(rr(tau * one_minus, 30) * (Q30 - 2 * tau), 30)
    return (sat(frm + rr(p * delta, 30)), sat(rr(dp * velocity_scale, 30)),
            sat(rr(ddp * accel_scale, 38)))


def long_moves_past_one() -> list[int]:
    """Move lengths whose last tick has a phase of 2^30 or more (the rounding up of
    2^48 / T times T - 1 reaches 2^48)."""
    found = []
    for ticks in range(50_000_000, 50_000_400):
        inv = ((1 << 48) + ticks // 2) // ticks
        if ((ticks - 1) * inv) >> 18 >= Q30:
            found.append(ticks)
    return found[:3]


@pytest.mark.parametrize("ticks", long_moves_past_one())
def test_the_last_ticks_of_a_long_move_match_the_int64_definition(ticks):
    """The phase passes 2^30 at the last tick, where 2 tau in int32 would overflow (1 - 2 tau
    is formed as one_minus - tau). Mutation caught: dp rounded with another shift (the
    values differ from the definition)."""
    move = ffi.new("struct traj_move *")
    frm, to = -(40 << 16), 90 << 16
    lib.traj_move_quintic(move, frm, to, ticks)
    pt = ffi.new("struct traj_point *")
    for tick in (ticks - 1, ticks - 2, ticks // 2, ticks // 3, 1):
        lib.traj_eval(move, tick, pt)
        assert (pt.angle, pt.velocity, pt.accel) == definition(frm, to, ticks, tick), tick


@pytest.mark.parametrize("frm, to, ticks", [
    (20 << 16, 40 << 16, 3000),                   # the paper's high-speed leg
    (40 << 16, 20 << 16, 10000),
    (-(1 << 31), (1 << 31) - 1, 1000),            # the widest move: velocity saturates
    ((1 << 31) - 1, -(1 << 31), 7),
])
def test_every_tick_of_a_move_matches_the_int64_definition(frm, to, ticks):
    """Angle, velocity and acceleration to the bit at every tick. Mutations caught: p''
    (ddp) in int32 (it reaches 6.2e9 at tau = 0.21 and wraps), p's bracket's 15 tau in
    int32 (it passes 2^31; the run fails)."""
    move = ffi.new("struct traj_move *")
    lib.traj_move_quintic(move, frm, to, ticks)
    pt = ffi.new("struct traj_point *")
    got, want = [], []
    for tick in range(ticks + 2):
        lib.traj_eval(move, tick, pt)
        got.append((pt.angle, pt.velocity, pt.accel))
        want.append(definition(frm, to, ticks, tick) if tick < ticks else
                    (sat(frm + sat(to - frm)), 0, 0))
    assert got == want
