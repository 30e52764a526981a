// Law configuration from parameters, bumpless start and switch, and the per-tick step
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "control.h" // declarations
#include "app.h"     // dev

void control_build(struct control *c)
{
    const int32_t *v = dev.params.v;
    struct estimator_config est = {
        .prefilter_order = (uint8_t)v[P_PREFILTER_ORDER],
        .prefilter_alpha = v[P_PREFILTER_ALPHA],
        .delay = (uint8_t)v[P_EST_DELAY],
    };
    c->limit = (struct output_limit){ .u_max = v[P_I_MAX], .slew_max = v[P_SLEW_MAX] };
    struct tde_config tde = { .mbar = v[P_MBAR], .eta_alpha = v[P_ETA_ALPHA], .limit = c->limit };
    struct tdesmc_config t = {
        .est = est, .tde = tde, .lambda1 = v[P_LAMBDA1], .lambda2 = v[P_LAMBDA2], .k = v[P_K],
        .hold_band = v[P_HOLD_BAND], .ff_current = v[P_FF_CURRENT], .ff_velocity = v[P_FF_VELOCITY],
        .ff_lead = v[P_FF_LEAD], .ivf_gain = v[P_IVF_GAIN],
    };
    struct lsmc_config l = { .est = est, .tde = tde, .lambda1 = v[P_LSMC_LAMBDA],
                             .lambda2 = v[P_LAMBDA2] };
    struct pid_config p = {
        .est = est, .kp = v[P_PID_KP], .ki = v[P_PID_KI], .kd = v[P_PID_KD],
        .deriv_alpha = v[P_PID_DERIV_ALPHA], .limit = c->limit,
    };
    tdesmc_init(&c->tdesmc, &t);
    lsmc_init(&c->lsmc, &l);
    pid_init(&c->pid, &p);
}

void control_configure(q16_t angle, q16_t u)
{
    control_build(&dev.control);
    if (dev.state == STATE_RUNNING)
        control_start(angle, u);
}

void control_start(q16_t angle, q16_t u)
{
    struct control *c = &dev.control;
    c->law = (uint8_t)dev.params.v[P_LAW];
    switch (c->law) {
    case LAW_TDESMC:
        tdesmc_reset(&c->tdesmc, angle, u);
        break;
    case LAW_LSMC:
        lsmc_reset(&c->lsmc, angle, u);
        break;
    default:
        pid_reset(&c->pid, angle, u);
        break;
    }
}

q16_t control_step(const struct traj_point *ref, q16_t angle, struct ctrl_signals *sig)
{
    struct control *c = &dev.control;
    q16_t u;
    switch (c->law) {
    case LAW_TDESMC:
        u = tdesmc_step(&c->tdesmc, ref, angle);
        *sig = c->tdesmc.sig;
        break;
    case LAW_LSMC:
        u = lsmc_step(&c->lsmc, ref, angle);
        *sig = c->lsmc.sig;
        break;
    default:
        u = pid_step(&c->pid, ref, angle);
        *sig = c->pid.sig;
        break;
    }
    return u;
}
