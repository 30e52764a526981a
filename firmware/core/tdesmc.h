// Hyperbolic-tangent sliding-mode control with time-delay estimation, eq. (14)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_TDESMC_H
#define SMACTL_TDESMC_H

#include "estimator.h" // struct estimator
#include "signals.h"   // struct ctrl_signals
#include "tde.h"       // struct tde
#include "traj.h"      // struct traj_point

struct tdesmc_config {
    struct estimator_config est;
    struct tde_config tde;
    q16_t lambda1; // velocity bound of the surface [deg/s], 0..1000 (paper: 8)
    q16_t lambda2; // reaching rate [1/s], 0..1000 (paper: 8)
    q16_t k;       // tanh slope [1/deg], 0..100 (paper: 1)
    // Extensions, all 0 in the paper's law (docs/control.md):
    q16_t hold_band;   // at a set point, |e| below it [deg] holds the output (until 2x), 0..10
    q16_t ff_current;  // reversal feed-forward h [A]: +-h by the sign of theta_d-dot, 0..2
    q16_t ff_velocity; // |theta_d-dot| [deg/s] at which the feed-forward is full, 0.01..1000
    q16_t ff_lead;     // [s] the feed-forward acts on theta_d-dot + this * theta_d-ddot, and the
                       // TDE update is frozen while that and theta_d-dot differ in sign, 0..10
    q16_t ivf_gain;    // ideal velocity feedback [1/s]: v gets this * (ideal - measured velocity),
                       // the ideal velocity the integral of v, 0..1000
};

struct tdesmc {
    struct estimator est;
    struct tde tde;
    q16_t lambda1;
    q16_t lambda2;
    q16_t k;
    q16_t lambda1_k;       // lambda1 * k [1/s], at most 2^30 (16384)
    q16_t lambda1_lambda2; // [deg/s^2], saturated at 32768
    q16_t hold_band;
    q16_t ff_current;
    q16_t ff_gain;         // ff_current / ff_velocity [A s/deg]
    q16_t ff_lead;         // [s]
    q8_t lead_accel;       // the reference acceleration, low-passed for the lead [deg/s^2]
    q16_t ivf_gain;        // [1/s]
    q16_t ivf_error;       // ideal less measured velocity [deg/s]
    q16_t ivf_velocity;    // the measured velocity of the last step [deg/s]
    q16_t ffwd;            // profile current [A] the caller sets before each step (ffwd.h),
                           // |ffwd| <= 4 A; 0 after init
    uint8_t holding;       // 1 while hold-and-track keeps the output
    uint8_t extended;      // 1 if ff_lead or ivf_gain is set
    struct ctrl_signals sig;
};

// Gains outside their ranges are clamped into them.
void tdesmc_init(struct tdesmc *c, const struct tdesmc_config *cfg);

// Bumpless start: the plant rests at angle [deg] under current u [A], of which ffwd
// (the profile's current the caller last set, 0 after init) is kept out of the TDE.
void tdesmc_reset(struct tdesmc *c, q16_t angle, q16_t u);

// One control period: reference point and measured angle [deg, Q16.16] in,
// applied current [A, Q16.16] out, clamped to [0, u_max].
// Scaling and Overflow: e, e-dot and s are Q16.16 and saturate; see
// tde_desired_accel and tde_step for the rest.
q16_t tdesmc_step(struct tdesmc *c, const struct traj_point *ref, q16_t angle);

#endif // tdesmc.h
