// Range clamps applied to gains when a law is initialised
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_GAINS_H
#define SMACTL_GAINS_H

#include "fixmath.h" // q16_t, clamp_i32
#include "limit.h"   // struct output_limit

// The overflow analysis of every law assumes gains below these bounds.
static const q16_t GAIN_RATE_MAX = 1000 * 65536; // lambdas [1/s] or [deg/s], Kp, Kd, Ki
static const q16_t GAIN_SLOPE_MAX = 100 * 65536; // k [1/deg]
// Products of gains (lambda1 k) and output limits stay at or below 2^30, so that
// sums with another bounded term need no saturation in the step.
static const q16_t GAIN_PRODUCT_MAX = 1 << 30;
static const q16_t OUTPUT_LIMIT_MAX = 1 << 30; // u_max, slew [A], 16384 A

static inline q16_t gain_clamp(q16_t g, q16_t max)
{
    return clamp_i32(g, 0, max);
}

// Output limits clamped into [0, OUTPUT_LIMIT_MAX].
static inline struct output_limit output_limit_clamp(struct output_limit lim)
{
    lim.u_max = gain_clamp(lim.u_max, OUTPUT_LIMIT_MAX);
    lim.slew_max = gain_clamp(lim.slew_max, OUTPUT_LIMIT_MAX);
    return lim;
}

#endif // gains.h
