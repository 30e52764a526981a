// Output clamp and slew limit shared by every law
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_LIMIT_H
#define SMACTL_LIMIT_H

#include "fixmath.h" // q16_t, clamp_i32

// The wire can only be heated: the current lies in [0, u_max].
struct output_limit {
    q16_t u_max;    // [A], Q16.16
    q16_t slew_max; // largest change per tick [A], Q16.16; 0 disables the limit
};

// Apply the slew limit relative to u_prev, then clamp to [0, u_max].
// Scaling and Overflow: all Q16.16 [A]. u_prev is a previous output, in
// [0, u_max], and init clamps u_max and slew_max to 2^30 (gains.h), so
// u_prev +- slew_max cannot overflow.
static inline q16_t output_limit_apply(const struct output_limit *lim, q16_t u, q16_t u_prev)
{
    if (lim->slew_max > 0)
        u = clamp_i32(u, u_prev - lim->slew_max, u_prev + lim->slew_max);
    return clamp_i32(u, 0, lim->u_max);
}

#endif // limit.h
