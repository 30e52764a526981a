// Angle prefilter and numerical differentiation shared by every law
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "estimator.h" // struct estimator

CORE_INIT void estimator_init(struct estimator *est, const struct estimator_config *cfg)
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
    est->velocity_gain_neg = -est->velocity_gain;
    est->accel_gain_neg2 = -2 * est->accel_gain; // |2.56e8 * 2| fits int32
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
