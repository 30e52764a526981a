// Angle prefilter and numerical differentiation shared by every law
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "estimator.h" // struct estimator

static const uint8_t HISTORY_MASK = EST_HISTORY_LEN - 1;

void estimator_init(struct estimator *est, const struct estimator_config *cfg)
{
    uint8_t order = cfg->prefilter_order;
    est->order = (order > EST_MAX_ORDER) ? EST_MAX_ORDER : order;
    est->alpha = (cfg->prefilter_alpha < 1) ? 1 : cfg->prefilter_alpha;
    uint8_t n = cfg->delay;
    est->delay = (n < 1) ? 1 : ((n > EST_MAX_DELAY) ? EST_MAX_DELAY : n);
    int64_t rate = CTRL_RATE_HZ;
    int64_t n2 = (int64_t)est->delay * est->delay;
    // Divisions happen here, once, never in the 1 kHz step.
    est->velocity_gain = (int32_t)((rate * 65536 + est->delay / 2) / est->delay);
    est->accel_gain = (int32_t)((rate * rate * 256 + n2 / 2) / n2);
    estimator_reset(est, 0);
}

void estimator_reset(struct estimator *est, q16_t angle)
{
    q24_t a = q24_from_q16(angle);
    for (unsigned i = 0; i < EST_MAX_ORDER; i++)
        est->stage[i] = a;
    for (unsigned i = 0; i < EST_HISTORY_LEN; i++)
        est->history[i] = a;
    est->head = 0;
}

void estimator_update(struct estimator *est, q16_t angle, struct estimate *out)
{
    q24_t x = q24_from_q16(angle);
    for (unsigned i = 0; i < est->order; i++) {
        est->stage[i] = lpf1_step(est->stage[i], x, est->alpha);
        x = est->stage[i];
    }
    est->head = (uint8_t)((est->head + 1u) & HISTORY_MASK);
    est->history[est->head] = x;
    q24_t x_n = est->history[((unsigned)est->head - est->delay) & HISTORY_MASK];
    q24_t x_2n = est->history[((unsigned)est->head - 2u * est->delay) & HISTORY_MASK];

    // Scaling: Q8.24 difference times Q16.16 gain is Q.40; >> 24 gives Q16.16.
    int64_t d1 = (int64_t)x - x_n;
    out->velocity = sat_i32(rshift_round_i64(d1 * est->velocity_gain, 24u));
    // Q8.24 second difference times Q24.8 gain is Q.32; >> 24 gives Q24.8.
    int64_t d2 = (int64_t)x - 2 * (int64_t)x_n + x_2n;
    out->accel = sat_i32(rshift_round_i64(d2 * est->accel_gain, 24u));
    out->angle = q16_from_q24(x);
}
