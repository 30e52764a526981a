// Time-delay estimation of the lumped nonlinearity, paper eqs. (9) and (13)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "tde.h" // struct tde

static const uint8_t TDE_MASK = TDE_HISTORY_LEN - 1;

void tde_init(struct tde *tde, const struct tde_config *cfg, uint8_t delay)
{
    tde->mbar = (cfg->mbar < 0) ? 0 : cfg->mbar;
    tde->eta_alpha = (cfg->eta_alpha < 0) ? 0 : cfg->eta_alpha;
    tde->limit.u_max = (cfg->limit.u_max < 0) ? 0 : cfg->limit.u_max;
    tde->limit.slew_max = (cfg->limit.slew_max < 0) ? 0 : cfg->limit.slew_max;
    tde->delay = (delay >= TDE_HISTORY_LEN) ? (uint8_t)(TDE_HISTORY_LEN - 1) : delay;
    tde_reset(tde, 0);
}

void tde_reset(struct tde *tde, q16_t u)
{
    for (unsigned i = 0; i < TDE_HISTORY_LEN; i++)
        tde->applied[i] = u;
    tde->head = 0;
    tde->eta_hat = u;
}

q16_t tde_step(struct tde *tde, q8_t v, q8_t accel_delayed)
{
    q16_t u_delayed = tde->applied[((unsigned)tde->head + 1u - tde->delay) & TDE_MASK];
    q16_t eta = sub_sat(u_delayed, mul_shift_sat(tde->mbar, accel_delayed, 23u));
    tde->eta_hat = (tde->eta_alpha > 0) ? lpf1_step(tde->eta_hat, eta, tde->eta_alpha) : eta;
    q16_t u = add_sat(mul_shift_sat(tde->mbar, v, 23u), tde->eta_hat);
    u = output_limit_apply(&tde->limit, u, tde->applied[tde->head]);
    tde->head = (uint8_t)((tde->head + 1u) & TDE_MASK);
    tde->applied[tde->head] = u;
    return u;
}
