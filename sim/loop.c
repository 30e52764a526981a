// Closed loop in lockstep: a firmware law against the simulated rig and plant
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "loop.h" // loop_run
#include <math.h>   // llround
#include <stddef.h> // NULL

struct law {
    enum loop_law kind;
    union {
        struct pid pid;
        struct tdesmc tdesmc;
        struct lsmc lsmc;
    } c;
};

static void law_init(struct law *law, const struct loop_config *cfg, q16_t angle, q16_t u)
{
    law->kind = cfg->law;
    switch (cfg->law) {
    case LOOP_PID:
        pid_init(&law->c.pid, &cfg->pid);
        pid_reset(&law->c.pid, angle, u);
        break;
    case LOOP_TDESMC:
        tdesmc_init(&law->c.tdesmc, &cfg->tdesmc);
        tdesmc_reset(&law->c.tdesmc, angle, u);
        break;
    case LOOP_LSMC:
        lsmc_init(&law->c.lsmc, &cfg->lsmc);
        lsmc_reset(&law->c.lsmc, angle, u);
        break;
    }
}

static q16_t law_step(struct law *law, const struct traj_point *ref, q16_t angle, q16_t ffwd)
{
    switch (law->kind) {
    case LOOP_TDESMC:
        law->c.tdesmc.ffwd = ffwd;
        return tdesmc_step(&law->c.tdesmc, ref, angle);
    case LOOP_LSMC:
        law->c.lsmc.ffwd = ffwd;
        return lsmc_step(&law->c.lsmc, ref, angle);
    case LOOP_PID:
    default:
        law->c.pid.ffwd = ffwd;
        return pid_step(&law->c.pid, ref, angle);
    }
}

static const double Q16_PER_UNIT = 65536.0;

static void record(const struct loop_trace *out, uint32_t k, const struct traj_point *ref,
                   double theta, q16_t angle, const struct plant *plant, q16_t u, int32_t dac,
                   double commanded)
{
    if (out->theta_ref)
        out->theta_ref[k] = (double)ref->angle / Q16_PER_UNIT;
    if (out->theta_true)
        out->theta_true[k] = theta;
    if (out->theta_meas)
        out->theta_meas[k] = (double)angle / Q16_PER_UNIT;
    if (out->temperature)
        out->temperature[k] = plant->s.temperature;
    if (out->xi)
        out->xi[k] = plant->s.xi;
    if (out->u)
        out->u[k] = u;
    if (out->dac_code)
        out->dac_code[k] = dac;
    if (out->current)
        out->current[k] = commanded;
}

int loop_run(const struct loop_config *cfg, const struct plant_params *plant_params,
             const struct rig_params *rig_params, const struct loop_trace *out)
{
    struct plant plant;
    struct rig rig;
    if (cfg->law != LOOP_PID && cfg->law != LOOP_TDESMC && cfg->law != LOOP_LSMC)
        return -1;
    if (cfg->ffwd_count != 0
        && (cfg->ffwd_count > FFWD_CAPACITY || cfg->ffwd_knots == NULL
            || cfg->ffwd_shift < FFWD_SHIFT_MIN || cfg->ffwd_shift > FFWD_SHIFT_MAX))
        return -1;
    if (plant_init(&plant, plant_params) != 0
        || rig_init(&rig, rig_params, plant_params->substep, plant_params->substeps_per_tick) != 0)
        return -1;
    struct traj_point ref;
    traj_seq_eval(&cfg->traj, 0, &ref);
    double hold = plant_set_equilibrium(&plant, (double)ref.angle / Q16_PER_UNIT);
    if (hold < 0.0)
        return -2;
    rig_reset(&rig, hold);
    // Start as the firmware's run command does (firmware/app/state.c): the law from the
    // measured angle and no current, while the reference holds the trajectory's start
    // for the settle time. Then every tick samples, steps the law, drives the DAC and
    // advances the plant, in the firmware's order.
    int32_t code = rig_sample(&rig, plant_angle(&plant));
    q16_t angle = rig_angle_q16(&rig, code);
    struct law law;
    law_init(&law, cfg, angle, 0);
    struct traj_move settle;
    traj_move_hold(&settle, ref.angle, cfg->settle_ticks);

    double current[PLANT_MAX_SUBSTEPS];
    uint32_t total = cfg->settle_ticks + cfg->ticks;
    for (uint32_t tick = 0; tick < total; tick++) {
        int recording = tick >= cfg->settle_ticks;
        uint32_t k = tick - cfg->settle_ticks; // the trajectory's tick while recording
        if (recording && k == cfg->load_change_tick && plant_set_load(&plant, cfg->load_after) != 0)
            return -1;
        if (recording)
            traj_seq_eval(&cfg->traj, k, &ref);
        else
            traj_eval(&settle, tick, &ref);
        double theta = plant_angle(&plant);
        if (tick > 0) {
            code = rig_sample(&rig, theta);
            angle = rig_angle_q16(&rig, code);
        }
        struct traj_point tracked = ref; // the record keeps the reference itself
        if (recording && cfg->preview_ticks != 0)
            traj_seq_preview(&cfg->traj, k, cfg->preview_ticks, &tracked);
        q16_t ffwd = ffwd_at(cfg->ffwd_knots, cfg->ffwd_count, cfg->ffwd_shift,
                             recording ? k : 0u);
        q16_t u = law_step(&law, &tracked, angle, ffwd);
        int32_t dac = rig_dac_code(&rig, u);
        double commanded = rig_drive(&rig, dac, current);
        if (recording)
            record(out, k, &ref, theta, angle, &plant, u, dac, commanded);
        plant_tick(&plant, current);
    }
    return 0;
}
