// Linear-surface sliding-mode control with the same TDE, for the Fig. 2 comparison
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "lsmc.h"  // struct lsmc
#include "gains.h" // gain_clamp

CORE_INIT void lsmc_init(struct lsmc *c, const struct lsmc_config *cfg)
{
    estimator_init(&c->est, &cfg->est);
    tde_init(&c->tde, &cfg->tde, c->est.delay);
    c->lambda1 = gain_clamp(cfg->lambda1, GAIN_RATE_MAX);
    q16_t lambda2 = gain_clamp(cfg->lambda2, GAIN_RATE_MAX);
    c->damping = add_sat(c->lambda1, lambda2);
    c->stiffness = mul_shift_sat(c->lambda1, lambda2, 16u);
    c->ffwd = 0;
    lsmc_reset(c, 0, 0);
}

void lsmc_reset(struct lsmc *c, q16_t angle, q16_t u)
{
    estimator_reset(&c->est, angle);
    tde_reset(&c->tde, u, c->ffwd);
    c->sig = (struct ctrl_signals){ .angle_filtered = angle, .eta_hat = u, .u = u };
}

q16_t lsmc_step(struct lsmc *c, const struct traj_point *ref, q16_t angle)
{
    struct estimate m;
    estimator_update(&c->est, angle, &m);
    q16_t e = sub_sat(ref->angle, m.angle);
    q16_t e_dot = sub_sat(ref->velocity, m.velocity);
    q8_t v = tde_desired_accel(ref->accel, c->damping, e_dot, c->stiffness, e);
    q16_t u = tde_step(&c->tde, v, m.accel, c->ffwd);

    q16_t s = add_sat(e_dot, mul_shift_sat(c->lambda1, e, 16u));
    signals_record(&c->sig, &m, e, e_dot, s, c->tde.eta_hat, u);
    return u;
}
