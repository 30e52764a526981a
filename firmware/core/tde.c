// Time-delay estimation of the lumped nonlinearity, paper eqs. (9) and (13)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "tde.h"   // struct tde
#include "gains.h" // output_limit_clamp

CORE_INIT void tde_init(struct tde *tde, const struct tde_config *cfg, uint8_t delay)
{
    tde->mbar_q40 = clamp_i32(cfg->mbar, 0, MBAR_MAX_Q31) * 512;
    tde->eta_alpha = (cfg->eta_alpha < 0) ? 0 : cfg->eta_alpha;
    tde->limit = output_limit_clamp(cfg->limit);
    tde->delay = (delay >= TDE_HISTORY_LEN) ? (uint8_t)(TDE_HISTORY_LEN - 1) : delay;
    tde_reset(tde, 0, 0);
}

void tde_reset(struct tde *tde, q16_t u, q16_t ff)
{
    q16_t w = sub_sat(u, ff);
    for (unsigned i = 0; i < TDE_HISTORY_LEN; i++)
        tde->applied[i] = w;
    tde->head = 0;
    tde->u_applied = u;
    tde->eta_hat = w;
}
