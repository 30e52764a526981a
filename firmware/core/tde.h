// Time-delay estimation of the lumped nonlinearity, paper eqs. (9) and (13)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_TDE_H
#define SMACTL_TDE_H

#include <stdint.h>  // uint8_t
#include "fixmath.h" // formats
#include "limit.h"   // struct output_limit

enum { TDE_HISTORY_LEN = 16 }; // power of two above EST_MAX_DELAY

struct tde_config {
    q31_t mbar;         // m-bar [A/(deg/s^2)], Q0.31 (paper: 0.001)
    q31_t eta_alpha;    // low-pass coefficient on eta-hat, Q0.31; 0 = no filter (paper)
    struct output_limit limit;
};

struct tde {
    q31_t mbar;
    q31_t eta_alpha;
    struct output_limit limit;
    uint8_t delay;                // n, equal to the estimator's
    uint8_t head;
    q16_t applied[TDE_HISTORY_LEN]; // clamped outputs u(k - i) [A]
    q16_t eta_hat;                // last estimate [A]
};

void tde_init(struct tde *tde, const struct tde_config *cfg, uint8_t delay);

// Start from a steady state in which u [A] holds the plant still: eta-hat = u.
void tde_reset(struct tde *tde, q16_t u);

// u = mbar * v + eta_hat, eta_hat = u(t - nL) - mbar * accel(t - nL), with the
// optional filter on eta_hat, then the output limit. The applied (clamped) u is
// what enters the history, which is the TDE's anti-windup.
// Scaling and Overflow: v and accel in Q24.8 [deg/s^2]; their Q0.31 products
// with mbar are Q.39, rounded once to Q16.16 and saturated. Returns Q16.16 [A].
q16_t tde_step(struct tde *tde, q8_t v, q8_t accel_delayed);

// The desired acceleration of eq. (10): v = accel_ref + damping * e_dot + stiffness * shape,
// with shape = tanh(k e) for the tanh surface and shape = e for the linear one.
// Scaling and Overflow: accel_ref Q24.8 [deg/s^2]; damping [1/s], e_dot [deg/s],
// stiffness and shape Q16.16. The sum forms in Q.32 int64 and is rounded once to
// Q24.8 and saturated. The laws bound their gains so that it cannot overflow
// (each product stays below 2^62, accel_ref below 2^55).
static inline q8_t tde_desired_accel(q8_t accel_ref, q16_t damping, q16_t e_dot,
                                     q16_t stiffness, q16_t shape)
{
    int64_t sum = (int64_t)accel_ref * (1 << 24) + (int64_t)damping * e_dot
                  + (int64_t)stiffness * shape;
    return sat_i32(rshift_round_i64(sum, 24u));
}

#endif // tde.h
