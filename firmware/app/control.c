// Law configuration from parameters, bumpless start and switch, and the per-tick step
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "control.h"   // declarations
#include "hal/irq.h"   // hal_irq_save, hal_irq_restore
#include "limit.h"     // struct output_limit, output_limit_apply
#include "lsmc.h"      // struct lsmc
#include "owner.h"     // TICK_OWNED, POLL_OWNED
#include "param.h"     // param_values
#include "pid.h"       // struct pid
#include "tdesmc.h"    // struct tdesmc

struct control {
    struct tdesmc tdesmc;
    struct lsmc lsmc;
    struct pid pid;
    struct output_limit limit; // for open-loop current
    uint8_t law;               // enum law_value of the law being stepped
};

TICK_OWNED static struct control active; // stepped by the tick
POLL_OWNED static struct control staged; // built by the poll while have_staged is 0
TICK_OWNED static uint8_t have_staged;   // the tick clears it when it takes the copy

static void build(struct control *c)
{
    const int32_t *v = param_values();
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

void control_init(void)
{
    active = (struct control){ 0 };
    have_staged = 0;
}

// A copy the tick might take is withdrawn first, so the tick never reads one half built.
void control_stage(void)
{
    irqstatus_t flag = hal_irq_save();
    have_staged = 0;
    hal_irq_restore(flag);
    build(&staged);
    flag = hal_irq_save();
    have_staged = 1;
    hal_irq_restore(flag);
}

int control_take_staged(void)
{
    if (!have_staged)
        return 0;
    uint8_t law = active.law;
    active = staged;
    active.law = law;
    have_staged = 0;
    return 1;
}

// The laws' resets read the profile's current in u from their ffwd input.
void control_start(q16_t angle, q16_t u, q16_t ffwd)
{
    struct control *c = &active;
    c->law = (uint8_t)param_values()[P_LAW];
    switch (c->law) {
    case LAW_TDESMC:
        c->tdesmc.ffwd = ffwd;
        tdesmc_reset(&c->tdesmc, angle, u);
        break;
    case LAW_LSMC:
        c->lsmc.ffwd = ffwd;
        lsmc_reset(&c->lsmc, angle, u);
        break;
    default:
        c->pid.ffwd = ffwd;
        pid_reset(&c->pid, angle, u);
        break;
    }
}

q16_t control_step(const struct traj_point *ref, q16_t angle, q16_t ffwd,
                   struct ctrl_signals *sig)
{
    struct control *c = &active;
    q16_t u;
    switch (c->law) {
    case LAW_TDESMC:
        c->tdesmc.ffwd = ffwd;
        u = tdesmc_step(&c->tdesmc, ref, angle);
        *sig = c->tdesmc.sig;
        break;
    case LAW_LSMC:
        c->lsmc.ffwd = ffwd;
        u = lsmc_step(&c->lsmc, ref, angle);
        *sig = c->lsmc.sig;
        break;
    default:
        c->pid.ffwd = ffwd;
        u = pid_step(&c->pid, ref, angle);
        *sig = c->pid.sig;
        break;
    }
    return u;
}

q16_t control_open_loop(q16_t target, q16_t u_prev)
{
    return output_limit_apply(&active.limit, target, u_prev);
}
