// Closed loop in lockstep: a firmware law against the simulated rig and plant
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "loop.h" // loop_run
#include <math.h> // llround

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

static q16_t law_step(struct law *law, const struct traj_point *ref, q16_t angle)
{
    switch (law->kind) {
    case LOOP_TDESMC:
        return tdesmc_step(&law->c.tdesmc, ref, angle);
    case LOOP_LSMC:
        return lsmc_step(&law->c.lsmc, ref, angle);
    case LOOP_PID:
    default:
        return pid_step(&law->c.pid, ref, angle);
    }
}

static const double Q16_PER_UNIT = 65536.0;

int loop_run(const struct loop_config *cfg, const struct plant_params *plant_params,
             const struct rig_params *rig_params, const struct loop_trace *out)
{
    struct plant plant;
    struct rig rig;
    if (cfg->law != LOOP_PID && cfg->law != LOOP_TDESMC && cfg->law != LOOP_LSMC)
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
    struct law law;
    law_init(&law, cfg, ref.angle, (q16_t)llround(hold * Q16_PER_UNIT));

    double current[PLANT_MAX_SUBSTEPS];
    for (uint32_t k = 0; k < cfg->settle_ticks; k++) {
        int32_t code = rig_sample(&rig, plant_angle(&plant));
        q16_t u = law_step(&law, &ref, rig_angle_q16(&rig, code));
        rig_drive(&rig, rig_dac_code(&rig, u), current);
        plant_tick(&plant, current);
    }
    for (uint32_t k = 0; k < cfg->ticks; k++) {
        if (k == cfg->load_change_tick)
            plant_set_load(&plant, cfg->load_after);
        traj_seq_eval(&cfg->traj, k, &ref);
        double theta = plant_angle(&plant);
        int32_t adc = rig_sample(&rig, theta);
        q16_t angle = rig_angle_q16(&rig, adc);
        q16_t u = law_step(&law, &ref, angle);
        int32_t code = rig_dac_code(&rig, u);
        if (out->theta_ref)
            out->theta_ref[k] = (double)ref.angle / Q16_PER_UNIT;
        if (out->theta_true)
            out->theta_true[k] = theta;
        if (out->theta_meas)
            out->theta_meas[k] = (double)angle / Q16_PER_UNIT;
        if (out->temperature)
            out->temperature[k] = plant.s.temperature;
        if (out->xi)
            out->xi[k] = plant.s.xi;
        if (out->u)
            out->u[k] = u;
        if (out->dac_code)
            out->dac_code[k] = code;
        double commanded = rig_drive(&rig, code, current);
        if (out->current)
            out->current[k] = commanded;
        plant_tick(&plant, current);
    }
    return 0;
}
