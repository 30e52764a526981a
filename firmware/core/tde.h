// Time-delay estimation of the lumped nonlinearity, paper eqs. (9) and (13)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_TDE_H
#define SMACTL_TDE_H

#include <stdint.h>  // uint8_t
#include "fixmath.h" // formats
#include "limit.h"   // struct output_limit

enum { TDE_HISTORY_LEN = 16 }; // power of two above EST_MAX_DELAY

// m-bar is limited to MBAR_MAX_Q31 (2^-9 = 0.00195 A/(deg/s^2), twice the paper's
// 0.001): the step then holds it as, whose products with a Q24.8
// acceleration land in Q16.16 after exactly 32 bits of shift and cannot overflow.
static const q31_t MBAR_MAX_Q31 = (1 << 22) - 1;

struct tde_config {
    q31_t mbar;         // m-bar [A/(deg/s^2)], Q0.31, 0..MBAR_MAX_Q31 (paper: 0.001)
    q31_t eta_alpha;    // low-pass coefficient on eta-hat, Q0.31; 0 = no filter (paper)
    struct output_limit limit;
};

struct tde {
    int32_t mbar_q40;   // m-bar * 2^40
    q31_t eta_alpha;
    struct output_limit limit;
    uint8_t delay;                // n, equal to the estimator's
    uint8_t head;
    q16_t applied[TDE_HISTORY_LEN]; // clamped outputs less feed-forward, w(k - i) [A]
    q16_t u_applied;              // the last clamped output u(k - 1) [A]
    q16_t eta_hat;                // last estimate [A]
};

void tde_init(struct tde *tde, const struct tde_config *cfg, uint8_t delay);

// Start from a steady state in which u [A] holds the plant still, ff [A] of it the
// feed-forward: the history and eta-hat hold u - ff, the last output is u.
void tde_reset(struct tde *tde, q16_t u, q16_t ff);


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

// m-bar times a Q24.8 acceleration, rounded to Q16.16 [A]. The 32-bit
// shift with rounding is a single SMMULR on the Cortex-M4.
static inline q16_t mbar_times_accel(int32_t mbar_q40, q8_t accel)
{
    return (q16_t)(((int64_t)mbar_q40 * accel + ((int64_t)1 << 31)) >> 32);
}

// Record the applied output u less the feed-forward ff as the next history entry.
static inline q16_t tde_record(struct tde *tde, q16_t u, q16_t ff)
{
    tde->u_applied = u;
    tde->head = (uint8_t)((tde->head + 1u) & (TDE_HISTORY_LEN - 1u));
    tde->applied[tde->head] = u - ff;
    return u;
}

// u = mbar * v + eta_hat + ff, eta_hat = w(t - nL) - mbar * accel(t - nL), with the
// optional filter on eta_hat, then the output limit; w = u - ff is the applied output
// less the feed-forward, so that the TDE sees only the feedback part and ff acts at
// once instead of being absorbed (ff = 0: the paper's law). The history holds the
// applied (clamped) output, which is the TDE's anti-windup.
// Scaling and Overflow: v and accel in Q24.8 [deg/s^2]; their products with
// m-bar are Q.48, rounded once to Q16.16 by a 32-bit shift; they are
// below 2^30 in magnitude, so no saturation is needed. ff is Q16.16 [A] with
// |ff| <= 2^30 (the laws clamp it). Returns Q16.16 [A].
// Inline for the same reason as estimator_update.
static inline q16_t tde_step(struct tde *tde, q8_t v, q8_t accel_delayed, q16_t ff)
{
    unsigned mask = TDE_HISTORY_LEN - 1u;
    q16_t mbar_v = mbar_times_accel(tde->mbar_q40, v);
    q16_t w_delayed = tde->applied[((unsigned)tde->head + 1u - tde->delay) & mask];
    // w_delayed is in [-2^30, 2^31 - 2^30] and the product below 2^30: no overflow.
    q16_t eta = w_delayed - mbar_times_accel(tde->mbar_q40, accel_delayed);
    tde->eta_hat = (tde->eta_alpha > 0) ? lpf1_step(tde->eta_hat, eta, tde->eta_alpha) : eta;
    q16_t u = add_sat(add_sat(mbar_v, tde->eta_hat), ff);
    return tde_record(tde, output_limit_apply(&tde->limit, u, tde->u_applied), ff);
}

// Hold: apply the last output again and record it as if the TDE had chosen it, so
// that the estimate resumes from it (bumpless) when tde_step is next called.
static inline q16_t tde_hold(struct tde *tde, q16_t ff)
{
    return tde_record(tde, tde->u_applied, ff);
}

// Freeze: keep the feedback part w of the last step and add the feed-forward ff, so
// that only ff acts; the limit applies and the history records u - ff as in tde_step.
static inline q16_t tde_freeze(struct tde *tde, q16_t ff)
{
    q16_t u = add_sat(tde->applied[tde->head], ff);
    return tde_record(tde, output_limit_apply(&tde->limit, u, tde->u_applied), ff);
}

#endif // tde.h
