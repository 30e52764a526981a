// The selectable control law (TDE-HTSMC, linear SMC, PID) with bumpless switching
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_CONTROL_H
#define SMACTL_CONTROL_H

#include "fixmath.h" // q16_t
#include "signals.h" // struct ctrl_signals
#include "traj.h"    // struct traj_point

void control_init(void);

// The poll, after a parameter write that the laws depend on: build every law from the
// parameters (the build divides: outside the lock and the tick) into a staged copy.
void control_stage(void);

// Take a staged copy over as the laws being stepped; 1 if there was one. The tick, at
// its start, or the poll with the tick masked.
int control_take_staged(void);

// Start (or switch to) the law selected by the parameter from rest at angle under current
// u, of which ffwd is the feed-forward profile's (kept out of the law's own part). The
// tick, or the poll with the tick masked.
void control_start(q16_t angle, q16_t u, q16_t ffwd);

// One period of the active law with the feed-forward current ffwd [A] (|ffwd| <= 4 A)
// added before its output limit; fills sig with its internal signals.
q16_t control_step(const struct traj_point *ref, q16_t angle, q16_t ffwd,
                   struct ctrl_signals *sig);

// The open-loop output for a target current: clamped and slew-limited from u_prev.
q16_t control_open_loop(q16_t target, q16_t u_prev);

#endif // control.h
