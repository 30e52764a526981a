// Hyperbolic-tangent sliding-mode control with time-delay estimation, eq. (14)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "tdesmc.h" // struct tdesmc
#include "gains.h"  // gain_clamp
#include "lut.h"    // tanh_sech2_q16

void tdesmc_init(struct tdesmc *c, const struct tdesmc_config *cfg)
{
    estimator_init(&c->est, &cfg->est);
    tde_init(&c->tde, &cfg->tde, c->est.delay);
    c->lambda1 = gain_clamp(cfg->lambda1, GAIN_RATE_MAX);
    c->lambda2 = gain_clamp(cfg->lambda2, GAIN_RATE_MAX);
    c->k = gain_clamp(cfg->k, GAIN_SLOPE_MAX);
    c->lambda1_k = clamp_i32(mul_shift_sat(c->lambda1, c->k, 16u), 0, GAIN_PRODUCT_MAX);
    c->lambda1_lambda2 = mul_shift_sat(c->lambda1, c->lambda2, 16u);
    tdesmc_reset(c, 0, 0);
}

void tdesmc_reset(struct tdesmc *c, q16_t angle, q16_t u)
{
    estimator_reset(&c->est, angle);
    tde_reset(&c->tde, u);
    c->sig = (struct ctrl_signals){ .angle_filtered = angle, .eta_hat = u, .u = u };
}

q16_t tdesmc_step(struct tdesmc *c, const struct traj_point *ref, q16_t angle)
{
    struct estimate m;
    estimator_update(&c->est, angle, &m);
    q16_t e = sub_sat(ref->angle, m.angle);
    q16_t e_dot = sub_sat(ref->velocity, m.velocity);
    q16_t ke = mul_shift_sat(c->k, e, 16u);
    q16_t sech2;
    q16_t shape = tanh_sech2_q16(ke, &sech2);
    // Eq. (10): damping lambda1 k sech^2(k e) + lambda2 [1/s]. With sech^2 <= 1,
    // lambda1 k <= 2^30 and lambda2 <= 1000 the sum fits int32 unsaturated.
    q16_t damping = (q16_t)rshift_round_i64((int64_t)c->lambda1_k * sech2, 16u) + c->lambda2;
    q8_t v = tde_desired_accel(ref->accel, damping, e_dot, c->lambda1_lambda2, shape);
    q16_t u = tde_step(&c->tde, v, m.accel);

    // lambda1 <= 1000 and |tanh| < 1: the product needs no saturation.
    q16_t s = add_sat(e_dot, (q16_t)rshift_round_i64((int64_t)c->lambda1 * shape, 16u));
    signals_record(&c->sig, &m, e, e_dot, s, c->tde.eta_hat, u);
    return u;
}
