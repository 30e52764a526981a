// Angle prefilter and numerical differentiation shared by every law
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_ESTIMATOR_H
#define SMACTL_ESTIMATOR_H

#include <stdint.h>  // uint8_t
#include "fixmath.h" // q16_t, q24_t, q8_t, q31_t
#include "rate.h"    // CTRL_RATE_HZ

// Limits. The angle history is a power-of-two ring, so 2 * delay + 1 <= 32.
enum { EST_MAX_ORDER = 4, EST_MAX_DELAY = 15, EST_HISTORY_LEN = 32 };

struct estimator_config {
    uint8_t prefilter_order; // cascaded first-order sections, 0..4 (paper: 1)
    q31_t prefilter_alpha;   // per-section coefficient 1 - exp(-2*pi*fc/fs), Q0.31
    uint8_t delay;           // n: differentiation spacing in samples, 1..15 (paper: 1)
};

// What the laws need from the measurement at tick k.
struct estimate {
    q16_t angle;    // filtered angle theta_f(k) [deg], Q16.16
    q16_t velocity; // (theta_f(k) - theta_f(k-n)) / (n L) [deg/s], Q16.16
    q8_t accel;     // (theta_f(k) - 2 theta_f(k-n) + theta_f(k-2n)) / (n L)^2, i.e.
                    // the acceleration at t - nL [deg/s^2], Q24.8
};

struct estimator {
    q24_t stage[EST_MAX_ORDER];
    q24_t history[EST_HISTORY_LEN];
    uint8_t head;
    uint8_t order;
    uint8_t delay;
    q31_t alpha;
    int32_t velocity_gain; // fs / n, Q16.16
    int32_t accel_gain;    // fs^2 / n^2, Q24.8
    // The same gains negated (and doubled), so that each difference below is one
    // multiply-accumulate chain (SMULL, SMLAL) without subtractions.
    int32_t velocity_gain_neg;
    int32_t accel_gain_neg2;
};

// Out-of-range fields are clamped into their documented ranges.
void estimator_init(struct estimator *est, const struct estimator_config *cfg);

// Start from rest at angle [deg, Q16.16]: filter states and history all equal it.
void estimator_reset(struct estimator *est, q16_t angle);

// Take the measured angle theta(k) [deg, Q16.16] and update the estimate.
// Scaling and Overflow: the filter runs in Q8.24, so |angle| must stay below
// 128 deg (larger inputs saturate there). Velocity and acceleration saturate
// to int32 in their formats (32768 deg/s, 8.4e6 deg/s^2).
// Inline: it runs once per step of every law, and a call would cost the
// Cortex-M4 a tenth of the step's instructions.
static inline void estimator_update(struct estimator *est, q16_t angle, struct estimate *out)
{
    q24_t x = q24_from_q16(angle);
    for (unsigned i = 0; i < est->order; i++) {
        est->stage[i] = lpf1_step(est->stage[i], x, est->alpha);
        x = est->stage[i];
    }
    unsigned mask = EST_HISTORY_LEN - 1u;
    est->head = (uint8_t)((est->head + 1u) & mask);
    est->history[est->head] = x;
    q24_t x_n = est->history[((unsigned)est->head - est->delay) & mask];
    q24_t x_2n = est->history[((unsigned)est->head - 2u * est->delay) & mask];

    // Scaling: Q8.24 difference times Q16.16 gain is Q.40; >> 24 gives Q16.16.
    // The differences are expanded into products of single samples: the same
    // integer, but 32x32 multiplies instead of 33- and 34-bit operands.
    int64_t d1 = (int64_t)x * est->velocity_gain + (int64_t)x_n * est->velocity_gain_neg;
    out->velocity = sat_i32(rshift_round_i64(d1, 24u));
    // Q8.24 second difference times Q24.8 gain is Q.32; >> 24 gives Q24.8.
    int32_t ag = est->accel_gain;
    int64_t d2 = (int64_t)x * ag + (int64_t)x_n * est->accel_gain_neg2 + (int64_t)x_2n * ag;
    out->accel = sat_i32(rshift_round_i64(d2, 24u));
    out->angle = q16_from_q24(x);
}

#endif // estimator.h
