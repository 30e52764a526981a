// Feed-forward current profile: knots every 2^shift ticks, linear in between
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_FFWD_H
#define SMACTL_FFWD_H

#include <stdint.h>  // int16_t, uint32_t
#include "fixmath.h" // q16_t

// A knot is an int16 current in 1/8192 A (Q2.13, +-4 A); a profile holds at most
// FFWD_CAPACITY of them (65 s at 16 ms, 131 s at 32 ms). Knots lie 16 or 32 ticks
// apart, a power of two, so that the tick interpolates by a shift; a knot's current
// is limited to FFWD_KNOT_MAX (the largest i_max), so a profile cannot ask for more
// than the converter gives.
enum {
    FFWD_KNOT_FRAC_BITS = 13,
    FFWD_CAPACITY = 4096,
    FFWD_SHIFT_MIN = 4,
    FFWD_SHIFT_MAX = 5,
    FFWD_KNOT_MAX = 2 << FFWD_KNOT_FRAC_BITS,
};

// The profile's current [A, Q16.16] at tick (0 = its first knot): knot k acts at
// k << shift, linear in between, the last knot held after the end; no knots is 0.
// Header-only, so that the firmware's player and the simulated loop run the same
// instructions (bit-exact by construction) and the core library carries no code for it.
// Scaling and Overflow: |b - a| < 2^15 times frac < 2^5 times 8 stays below 2^23; the
// rounding shift of a negative value is arithmetic (GCC and Clang; C11 6.5.7 leaves
// it implementation-defined, never undefined). No division: shift is 4 or 5.
static inline q16_t ffwd_at(const int16_t *knots, uint32_t count, unsigned shift,
                            uint32_t tick)
{
    uint32_t i = tick >> shift;
    if (i + 1u >= count)
        return (count == 0u) ? 0 : (q16_t)knots[count - 1u] * 8;
    int32_t a = knots[i];
    int32_t step = (int32_t)knots[i + 1u] - a;
    int32_t frac = (int32_t)(tick - (i << shift)); // one instruction fewer than a mask
    // cppcheck-suppress shiftNegative
    return a * 8 + ((step * frac * 8 + (1 << (shift - 1u))) >> shift);
}

#endif // ffwd.h
