// Range clamps applied to gains when a law is initialised
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_GAINS_H
#define SMACTL_GAINS_H

#include "fixmath.h" // q16_t, clamp_i32

// The overflow analysis of every law assumes gains below these bounds.
static const q16_t GAIN_RATE_MAX = 1000 * 65536; // lambdas [1/s] or [deg/s], Kp, Kd, Ki
static const q16_t GAIN_SLOPE_MAX = 100 * 65536; // k [1/deg]

static inline q16_t gain_clamp(q16_t g, q16_t max)
{
    return clamp_i32(g, 0, max);
}

#endif // gains.h
