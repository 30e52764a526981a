// PID per eq. (15) with clamped-integration anti-windup and a derivative filter
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "pid.h"   // struct pid
#include "gains.h" // gain_clamp, output_limit_clamp

CORE_INIT void pid_init(struct pid *c, const struct pid_config *cfg)
{
    estimator_init(&c->est, &cfg->est);
    c->kp = gain_clamp(cfg->kp, GAIN_RATE_MAX);
    c->kd = gain_clamp(cfg->kd, GAIN_RATE_MAX);
    // Ki [Q16.16] / rate -> Q0.31: one division, here.
    int64_t ki = gain_clamp(cfg->ki, GAIN_RATE_MAX);
    c->ki_dt = (q31_t)((ki * 32768 + CTRL_RATE_HZ / 2) / CTRL_RATE_HZ);
    c->deriv_alpha = (cfg->deriv_alpha < 0) ? 0 : cfg->deriv_alpha;
    c->limit = output_limit_clamp(cfg->limit);
    c->ffwd = 0;
    pid_reset(c, 0, 0);
}

void pid_reset(struct pid *c, q16_t angle, q16_t u)
{
    estimator_reset(&c->est, angle);
    c->e_dot_filtered = 0;
    c->integral = 0;
    c->u_prev = clamp_i32(u, 0, c->limit.u_max);
    c->takeover = 1;
    c->sig = (struct ctrl_signals){ .angle_filtered = angle, .u = u };
}

q16_t pid_step(struct pid *c, const struct traj_point *ref, q16_t angle)
{
    struct estimate m;
    estimator_update(&c->est, angle, &m);
    q16_t e = sub_sat(ref->angle, m.angle);
    q16_t e_dot = sub_sat(ref->velocity, m.velocity);
    c->e_dot_filtered = (c->deriv_alpha > 0)
                            ? lpf1_step(c->e_dot_filtered, e_dot, c->deriv_alpha) : e_dot;

    int64_t bound = (int64_t)c->limit.u_max << 31;
    // Proportional and derivative terms in Q.32 [A]: each below 2^58 (pid.h).
    int64_t pd = (int64_t)c->kp * e + (int64_t)c->kd * c->e_dot_filtered;
    if (c->takeover) {
        // In Q.32: u_prev * 2^16 <= 2^46 and |pd| < 2^59, so the difference fits;
        // clamped to the integral's bound it shifts to Q16.47 below 2^61.
        // The profile's current (|ffwd| <= 2^18) is added after the sum, so it is not
        // the integral's to hold.
        int64_t want = ((int64_t)c->u_prev - c->ffwd) * 65536 - pd;
        int64_t lim = (int64_t)c->limit.u_max * 65536;
        want = (want < -lim) ? -lim : ((want > lim) ? lim : want);
        c->integral = (c->u_prev > 0) ? want * 32768 : 0;
        c->takeover = 0;
    }
    int pushes_up = (e > 0) && (c->u_prev >= c->limit.u_max);
    int pushes_down = (e < 0) && (c->u_prev <= 0);
    if (!pushes_up && !pushes_down) {
        int64_t integral = c->integral + (int64_t)c->ki_dt * e;
        c->integral = (integral > bound) ? bound : ((integral < -bound) ? -bound : integral);
    }
    int64_t sum = pd + rshift_round_i64(c->integral, 15u);
    // The profile's current is added before the output limit, which applies to the sum.
    q16_t u = add_sat(sat_i32(rshift_round_i64(sum, 16u)), c->ffwd);
    u = output_limit_apply(&c->limit, u, c->u_prev);
    c->u_prev = u;
    signals_record(&c->sig, &m, e, c->e_dot_filtered, 0, 0, u);
    return u;
}
