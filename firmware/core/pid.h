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
    q16_t ffwd;         // profile current [A] the caller sets before each step, |.| <= 4 A
    uint8_t takeover;   // set by pid_reset: the next step back-calculates the integral
    struct ctrl_signals sig;
};

void pid_init(struct pid *c, const struct pid_config *cfg);
// Bumpless switch from the applied current u [A]: the next step sets the integral
// to u minus its proportional and derivative terms (back-calculation), so that it
// outputs u again. A start from rest (u = 0) takes no integral: the first output is
// then the P and D terms, about 0 A when the reference is the measured angle, and a
// negative integral cannot hold back a start towards a distant reference.
void pid_reset(struct pid *c, q16_t angle, q16_t u);
// Scaling and Overflow: terms sum in Q.32 int64 (each below 2^58 with the gain
// bounds) and round once to Q16.16 [A]. The integrator stops while the output
// sits on a limit in the direction the error pushes it (clamping anti-windup).
q16_t pid_step(struct pid *c, const struct traj_point *ref, q16_t angle);

#endif // pid.h
