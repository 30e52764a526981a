// Internal signals of a law's last step, for telemetry and tests
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_SIGNALS_H
#define SMACTL_SIGNALS_H

#include "estimator.h" // struct estimate
#include "fixmath.h"   // q16_t, q8_t

// All Q16.16 unless noted. Laws leave the fields they do not have at zero.
struct ctrl_signals {
    q16_t angle_filtered; // theta_f [deg]
    q16_t error;          // e = theta_d - theta_f [deg]
    q16_t error_rate;     // e-dot [deg/s]
    q16_t surface;        // s [deg/s]
    q8_t accel_delayed;   // theta-ddot(t - nL) [deg/s^2], Q24.8
    q16_t eta_hat;        // TDE estimate [A]
    q16_t u;              // applied output [A]
};

static inline void signals_record(struct ctrl_signals *sig, const struct estimate *m,
                                  q16_t e, q16_t e_dot, q16_t s, q16_t eta_hat, q16_t u)
{
    sig->angle_filtered = m->angle;
    sig->error = e;
    sig->error_rate = e_dot;
    sig->surface = s;
    sig->accel_delayed = m->accel;
    sig->eta_hat = eta_hat;
    sig->u = u;
}

#endif // signals.h
