// Closed loop in lockstep: a firmware law against the simulated rig and plant
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_SIM_LOOP_H
#define SMACTL_SIM_LOOP_H

#include <stdint.h> // uint32_t, int32_t, int16_t
#include "ffwd.h"   // ffwd_at
#include "lsmc.h"   // struct lsmc_config
#include "pid.h"    // struct pid_config
#include "plant.h"  // struct plant_params
#include "rig.h"    // struct rig_params
#include "tdesmc.h" // struct tdesmc_config
#include "traj.h"   // struct traj_seq

enum loop_law { LOOP_PID = 0, LOOP_TDESMC = 1, LOOP_LSMC = 2 };

static const uint32_t LOOP_NO_LOAD_CHANGE = UINT32_MAX;

struct loop_config {
    enum loop_law law;
    struct pid_config pid;       // used when law == LOOP_PID
    struct tdesmc_config tdesmc; // used when law == LOOP_TDESMC
    struct lsmc_config lsmc;     // used when law == LOOP_LSMC
    struct traj_seq traj;
    uint32_t ticks;              // recorded ticks from t = 0
    uint32_t settle_ticks;       // the law holds the trajectory's start this long before t = 0
    uint32_t load_change_tick;   // tick at which F_ext becomes load_after; LOOP_NO_LOAD_CHANGE
    double load_after;           // [N]
    uint32_t preview_ticks;      // cooling preview (traj_seq_preview); 0 = off
    const int16_t *ffwd_knots;   // feed-forward profile (ffwd.h), played as the firmware
    uint32_t ffwd_count;         // plays it: tick 0 = the trajectory's start, the first
    uint8_t ffwd_shift;          // knot held while settling; ffwd_count 0 = none
};

// Per-tick outputs, each an array of cfg->ticks elements the caller owns; NULL skips it.
struct loop_trace {
    double *theta_ref;   // theta_d [deg]
    double *theta_true;  // simulated angle at the sample instant [deg]
    double *theta_meas;  // ADC angle the firmware saw [deg]
    double *current;     // converter output for the DAC code (before lag) [A]
    double *temperature; // wire temperature [degC]
    double *xi;          // martensite fraction
    int32_t *u;          // the law's output [A, Q16.16]
    int32_t *dac_code;   // S626 code
};

// Settle the plant at rest at the trajectory's start angle (major heating branch),
// start the law as the firmware's run command does (from the measured angle and no
// current), hold the trajectory's start for settle_ticks, then run cfg->ticks of it.
// Returns 0, -1 on bad parameters, -2 if the start angle is outside the stroke.
int loop_run(const struct loop_config *cfg, const struct plant_params *plant_params,
             const struct rig_params *rig_params, const struct loop_trace *out);

#endif // loop.h
