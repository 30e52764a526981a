// Linear-surface sliding-mode control with the same TDE, for the Fig. 2 comparison
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_LSMC_H
#define SMACTL_LSMC_H

#include "estimator.h" // struct estimator
#include "signals.h"   // struct ctrl_signals
#include "tde.h"       // struct tde
#include "traj.h"      // struct traj_point

// s = e-dot + lambda1 e; reaching law s-dot + lambda2 s = 0, so
// v = theta_d-ddot + (lambda1 + lambda2) e-dot + lambda1 lambda2 e.
struct lsmc_config {
    struct estimator_config est;
    struct tde_config tde;
    q16_t lambda1; // surface slope [1/s], 0..1000 (Fig. 2: 10)
    q16_t lambda2; // reaching rate [1/s], 0..1000
};

struct lsmc {
    struct estimator est;
    struct tde tde;
    q16_t lambda1;
    q16_t damping;   // lambda1 + lambda2 [1/s]
    q16_t stiffness; // lambda1 * lambda2 [1/s^2], saturated at 32768
    q16_t ffwd;      // profile current [A] the caller sets before each step, |.| <= 4 A
    struct ctrl_signals sig;
};

void lsmc_init(struct lsmc *c, const struct lsmc_config *cfg);
// Bumpless start as tdesmc_reset: u [A] includes ffwd, which the TDE keeps out.
void lsmc_reset(struct lsmc *c, q16_t angle, q16_t u);
// Scaling and Overflow: as tdesmc_step.
q16_t lsmc_step(struct lsmc *c, const struct traj_point *ref, q16_t angle);

#endif // lsmc.h
