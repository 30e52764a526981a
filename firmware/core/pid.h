// PID per eq. (15) with clamped-integration anti-windup and a derivative filter
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_PID_H
#define SMACTL_PID_H

#include "estimator.h" // struct estimator
#include "limit.h"     // struct output_limit
#include "signals.h"   // struct ctrl_signals
#include "traj.h"      // struct traj_point

struct pid_config {
    struct estimator_config est;
    q16_t kp;          // [A/deg], 0..1000
    q16_t ki;          // [A/(deg s)], 0..1000
    q16_t kd;          // [A/(deg/s)], 0..1000
    q31_t deriv_alpha; // low-pass coefficient on e-dot, Q0.31; 0 = no filter
    struct output_limit limit;
};

struct pid {
    struct estimator est;
    q16_t kp;
    q16_t kd;
    q31_t ki_dt;        // Ki * L [A/deg per tick], Q0.31
    q31_t deriv_alpha;
    struct output_limit limit;
    q16_t e_dot_filtered;
    int64_t integral;   // Ki * sum(e) * L [A], Q16.47, within [-u_max, u_max]
    q16_t u_prev;
    struct ctrl_signals sig;
};

void pid_init(struct pid *c, const struct pid_config *cfg);
// Bumpless start: the integrator takes the current u [A] the plant rests under.
void pid_reset(struct pid *c, q16_t angle, q16_t u);
// Scaling and Overflow: terms sum in Q.32 int64 (each below 2^58 with the gain
// bounds) and round once to Q16.16 [A]. The integrator stops while the output
// sits on a limit in the direction the error pushes it (clamping anti-windup).
q16_t pid_step(struct pid *c, const struct traj_point *ref, q16_t angle);

#endif // pid.h
